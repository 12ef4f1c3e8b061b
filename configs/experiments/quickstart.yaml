# The README's main job: a tiny YOLOv7 on a small synthetic ULM360-style set
# (a vehicle-mounted pole camera: people and vehicles, d_max 12 m; its objects
# are large enough at 320 px for a short CPU training to detect them),
# trained briefly on the CPU (a few minutes on 2 cores). Not a measurement of
# the method: see docs/reproducing.md for the ablation.
base: [../hyp/tiny.yaml, ../hyp/fisheye.yaml, ../hyp/distance-forks.yaml, ../hyp/short-run.yaml]  # short-run: AdamW
name: quickstart
data:
  dataset: datasets/quickstart-ulm/dataset.yaml
  imgsz: 320
model:
  cfg: configs/models/yolov7-tiny.yaml
hyp:
  dist_fraction: 0.3333333333333333
train:
  epochs: 12
  batch: 16
  nbs: 16          # one optimizer step per batch: more updates in a short run
