# Distance intervals on the loaf CPU budget (docs/reproducing.md "Distance
# intervals (Y7-D-U)"): Y7-D against the same model with the distance-scale
# head (Laplace, detached-mean NLL), the data, overrides and 600 AdamW steps of
# configs/ablations/synth-loaf-cpu.yaml with OTA and clipping at 10 as its
# documented run; the head's variant is calibrated on val when its training
# ends, both are scored on test:
#   omnidist ablate --config configs/ablations/synth-loaf-cpu-intervals.yaml
# About 50 minutes a variant on 2 cores.
seed: 0
ablation:
  name: synth-loaf-cpu-intervals
  out: runs/ablation-synth-loaf-cpu-intervals
  dataset:
    path: datasets/abl-synth-loaf-512-n600
    synth: {preset: loaf, n: 600, seed: 0, imgsz: 512, perturb: 1}
  train_overrides: [seed=0, data.imgsz=512, train.epochs=20, train.batch=16, train.nbs=16,
                    train.optimizer=adamw, hyp.lr0=0.002, hyp.warmup_bias_lr=0.0,
                    hyp.warmup_epochs=1, hyp.warmup_min_iters=30, train.val_interval=2,
                    hyp.loss_ota=1, train.grad_clip=10]
  variants:
    - {name: Y7-D, folder: y7-d, config: configs/experiments/synth-loaf/y7-d.yaml}
    - {name: "Y7-D-U (Laplace)", folder: y7-d-u, config: configs/experiments/synth-loaf/y7-d.yaml,
       overrides: [model.distance_uncertainty=laplace]}
  eval: {split: test, shift_pp: [0], group_by: auto}
