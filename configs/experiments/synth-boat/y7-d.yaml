# Y7-D: distance head, L1 loss with 1/3 of the total weight.
base: base.yaml
name: synth-boat-y7-d
hyp:
  dist_fraction: 0.3333333333333333
