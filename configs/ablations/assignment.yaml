# 3-positive (the distance forks, now the experiment files' default) against
# OTA (official YOLOv7) with its gradient clipping, on the quickstart's
# ULM360-style set and budget (docs/training.md, "Assignment"):
#   omnidist ablate --config configs/ablations/assignment.yaml
seed: 0
ablation:
  name: assignment
  out: runs/ablation-assignment
  dataset:
    path: datasets/quickstart-ulm
    synth: {preset: ulm, n: 300, seed: 0, imgsz: 320, perturb: 1}
  train_overrides: [seed=0]
  variants:
    - {name: Y7-D (3-positive), folder: y7-d-3pos, config: configs/experiments/quickstart.yaml}
    - {name: Y7-D (OTA + clip 10), folder: y7-d-ota, config: configs/experiments/quickstart.yaml,
       overrides: [hyp.loss_ota=1, train.grad_clip=10.0]}
  baselines:
    - {name: Y7-Geo, folder: y7-geo, estimator: geometric, boxes_of: Y7-D (3-positive)}
  eval: {split: test, shift_pp: [0, 5], group_by: auto}
  speed: {enabled: false}
