# Y7-D+C: distance and camera-height heads, 1/6 of the weight each.
base: base.yaml
name: synth-ulm-y7-dc
model:
  camera_height: true
hyp:
  dist_fraction: 0.16666666666666666
  height_fraction: 0.16666666666666666
