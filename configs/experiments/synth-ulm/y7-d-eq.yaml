# Y7-D-Eq: as Y7-D, on the equirectangular twin of the dataset
# (omnidist convert --to equirect datasets/synth-ulm datasets/synth-ulm-eq).
base: [base.yaml, ../../hyp/equirect.yaml]
name: synth-ulm-y7-d-eq
data:
  dataset: datasets/synth-ulm-eq/dataset.yaml
hyp:
  dist_fraction: 0.3333333333333333
