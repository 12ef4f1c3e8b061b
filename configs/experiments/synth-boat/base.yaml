# Shared settings of the synth-boat experiments (dataset from: omnidist synth --preset boat).
base: [../../hyp/tiny.yaml, ../../hyp/fisheye.yaml, ../../hyp/distance-forks.yaml]
data:
  dataset: datasets/synth-boat/dataset.yaml
  imgsz: 512
model:
  cfg: configs/models/yolov7-tiny.yaml
train:
  epochs: 200
  batch: 16
