# Shared settings of the synth-loaf experiments (dataset from: omnidist synth --preset loaf).
base: [../../hyp/tiny.yaml, ../../hyp/fisheye.yaml, ../../hyp/distance-forks.yaml]
data:
  dataset: datasets/synth-loaf/dataset.yaml
  imgsz: 512
model:
  cfg: configs/models/yolov7-tiny.yaml
train:
  epochs: 200
  batch: 16
