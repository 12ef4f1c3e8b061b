# The paper's ablation on the synthetic ULM-style preset (docs/reproducing.md):
#   omnidist ablate --config configs/ablations/synth-ulm.yaml
#   omnidist report runs/ablation-synth-ulm
# Keys under `ablation:` are this runner's (the section is free-form in
# configs/default.yaml); seed and threads at the top level apply as usual.
seed: 0
ablation:
  name: synth-ulm
  out: runs/ablation-synth-ulm
  dataset:
    path: datasets/abl-synth-ulm                 # generated when missing:
    synth: {preset: ulm, n: 500, seed: 0, imgsz: 320, perturb: 1}
  # A smoke budget (~25 min on 2 cores): 2 epochs of 30 batches of 8 at 256 px
  # per variant, one AdamW step per batch (configs/hyp/short-run.yaml) — it
  # checks the whole pipeline, it does not train a detector (60 steps; see
  # docs/reproducing.md for budgets that do). For the paper's budget set
  # train_overrides to [seed=0] (200 epochs, imgsz 512, SGD, nominal batch 64).
  train_overrides: [seed=0, data.imgsz=256, train.max_iters=30, train.epochs=2, train.batch=8, train.nbs=8,
                    train.optimizer=adamw, hyp.lr0=0.002, hyp.warmup_bias_lr=0.0,
                    hyp.warmup_epochs=1, hyp.warmup_min_iters=10, train.plots=true]
  variants:
    - {name: Y7-w/oDist, folder: y7-wodist, config: configs/experiments/synth-ulm/y7-wodist.yaml}
    - {name: Y7-D, folder: y7-d, config: configs/experiments/synth-ulm/y7-d.yaml}
    - {name: Y7-D-Eq, folder: y7-d-eq, config: configs/experiments/synth-ulm/y7-d-eq.yaml, equirect: true}
    - {name: Y7-D+C, folder: y7-dc, config: configs/experiments/synth-ulm/y7-dc.yaml}
    - {name: Y7-D-Geo, folder: y7-d-geo, config: configs/experiments/synth-ulm/y7-d-geo.yaml}
    - {name: Y7-D-Geo+C, folder: y7-d-geo-c, config: configs/experiments/synth-ulm/y7-d-geo-c.yaml}
  baselines:
    - {name: Y7-Geo, folder: y7-geo, estimator: geometric, boxes_of: Y7-D}
    # Give the official Depth-Anything-V2 weights to score and time Y7-DA2 (docs/metrics.md):
    # depth_model: {arch: vits, weights: models/depth_anything_v2_vits.pth, output: disparity, n_lowest: 20}
    - {name: Y7-DA2, folder: y7-da2, estimator: depth-model, boxes_of: Y7-D, depth_model: {path: ""}}
  eval: {split: test, shift_pp: [0, 1, 5], group_by: auto}
  speed: {imgsz: 1024, iters: 20, warmup: 2}
