# The README's main job: a tiny YOLOv7 on a small synthetic LOAF-style set,
# trained briefly on the CPU (about ten minutes on 2 cores).
base: [../hyp/tiny.yaml, ../hyp/fisheye.yaml]
name: quickstart
data:
  dataset: datasets/quickstart-loaf/dataset.yaml
  imgsz: 320
model:
  cfg: configs/models/yolov7-tiny.yaml
hyp:
  dist_fraction: 0.3333333333333333
  warmup_min_iters: 50
train:
  epochs: 8
  batch: 16
