# Y7-D-Geo+C: Y7-D-Geo with the camera-height head, whose predicted height
# replaces the nominal one in the prior (so the height head constrains the
# distance); 1/6 of the weight each, as Y7-D+C.
base: base.yaml
name: synth-boat-y7-d-geo-c
model:
  camera_height: true
  distance_head: geometric_prior
  prior_height: predicted
hyp:
  dist_fraction: 0.16666666666666666
  height_fraction: 0.16666666666666666
