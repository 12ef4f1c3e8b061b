# Y7-D-Eq: as Y7-D, on the equirectangular twin of the dataset
# (omnidist convert --to equirect datasets/synth-loaf datasets/synth-loaf-eq).
base: [base.yaml, ../../hyp/equirect.yaml]
name: synth-loaf-y7-d-eq
data:
  dataset: datasets/synth-loaf-eq/dataset.yaml
hyp:
  dist_fraction: 0.3333333333333333
