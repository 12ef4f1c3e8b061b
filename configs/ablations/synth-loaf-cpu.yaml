# The loaf ablation at a budget that fits a 2-core CPU in ~90 minutes
# (docs/reproducing.md, "LOAF-style ablation at the CPU budget"):
#   omnidist ablate --config configs/ablations/synth-loaf-cpu.yaml
# Y7-w/oDist and Y7-D, yolov7-tiny at 512 px, 20 epochs of 30 batches of 16
# (600 optimizer steps each), with Y7-Geo scored on Y7-D's boxes.
# Why AdamW at lr 0.002 rather than YOLOv7's SGD at 0.01: in a run this short
# SGD does not get going (12 epochs x 15 steps at 512 px matched 0 test objects;
# AdamW matched its first objects after 120 steps). Ultralytics' trainer makes
# the same choice for runs under 10k iterations (AdamW, lr 0.002 for nc=1,
# bias warmup off). At 512 px the synthetic LOAF people are 5-23 px (median
# side ~8 px), so the far bins stay hard at this budget.
seed: 0
ablation:
  name: synth-loaf-cpu
  out: runs/ablation-synth-loaf-cpu
  dataset:
    path: datasets/abl-synth-loaf-512-n600
    synth: {preset: loaf, n: 600, seed: 0, imgsz: 512, perturb: 1}
  train_overrides: [seed=0, data.imgsz=512, train.epochs=20, train.batch=16, train.nbs=16,
                    train.optimizer=adamw, hyp.lr0=0.002, hyp.warmup_bias_lr=0.0,
                    hyp.warmup_epochs=1, hyp.warmup_min_iters=30, train.val_interval=2]
  variants:
    - {name: Y7-w/oDist, folder: y7-wodist, config: configs/experiments/synth-loaf/y7-wodist.yaml}
    - {name: Y7-D, folder: y7-d, config: configs/experiments/synth-loaf/y7-d.yaml}
  baselines:
    - {name: Y7-Geo, folder: y7-geo, estimator: geometric, boxes_of: Y7-D}
  eval: {split: test, shift_pp: [0, 1, 5], group_by: auto}
  speed: {imgsz: 1024, iters: 10, warmup: 2}
