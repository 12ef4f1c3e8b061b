# The README's main job: a tiny YOLOv7 on a small synthetic LOAF-style set,
# trained briefly on the CPU (a few minutes on 2 cores). Not a measurement of
# the method: see docs/reproducing.md for the ablation.
base: [../hyp/tiny.yaml, ../hyp/fisheye.yaml]
name: quickstart
data:
  dataset: datasets/quickstart-loaf/dataset.yaml
  imgsz: 320
model:
  cfg: configs/models/yolov7-tiny.yaml
hyp:
  dist_fraction: 0.3333333333333333
  warmup_epochs: 1
  warmup_min_iters: 30
train:
  epochs: 12
  batch: 16
  nbs: 16          # one optimizer step per batch: more updates in a short run
