# Y7-w/oDist: the detector alone (distance loss weight 0).
base: base.yaml
name: synth-boat-y7-wodist
model:
  distance: false
hyp:
  dist: 0.0
