# Y7-D-Eq: as Y7-D, on the equirectangular twin of the dataset
# (omnidist convert --to equirect datasets/synth-boat datasets/synth-boat-eq).
base: [base.yaml, ../../hyp/equirect.yaml]
name: synth-boat-y7-d-eq
data:
  dataset: datasets/synth-boat-eq/dataset.yaml
hyp:
  dist_fraction: 0.3333333333333333
