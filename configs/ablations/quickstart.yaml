# The README's main job (scripts/quickstart.sh): a small synthetic ULM360-style
# set, Y7-D (yolov7-tiny, configs/experiments/quickstart.yaml) trained briefly
# on the CPU, scored on the test split with its learned distances and with the
# geometric baseline (Y7-Geo) on the same boxes, the principal-point shift
# study and the speed at 1024×1024; then `omnidist report` prints the tables.
# A few minutes on 2 cores: a demonstration of the pipeline, not of the method
# (docs/reproducing.md has the full ablation).
seed: 0
ablation:
  name: quickstart
  out: runs/ablation-quickstart
  dataset:
    path: datasets/quickstart-ulm
    synth: {preset: ulm, n: 300, seed: 0, imgsz: 320, perturb: 1}
  train_overrides: [seed=0]
  variants:
    - {name: Y7-D, folder: y7-d, config: configs/experiments/quickstart.yaml}
  baselines:
    - {name: Y7-Geo, folder: y7-geo, estimator: geometric, boxes_of: Y7-D}
  eval: {split: test, shift_pp: [0, 1, 5], group_by: auto}
  speed: {imgsz: 1024, iters: 10, warmup: 2}
