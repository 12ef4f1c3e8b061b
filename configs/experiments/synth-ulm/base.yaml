# Shared settings of the synth-ulm experiments (dataset from: omnidist synth --preset ulm).
base: [../../hyp/tiny.yaml, ../../hyp/fisheye.yaml, ../../hyp/distance-forks.yaml]
data:
  dataset: datasets/synth-ulm/dataset.yaml
  imgsz: 512
model:
  cfg: configs/models/yolov7-tiny.yaml
train:
  epochs: 200
  batch: 16
