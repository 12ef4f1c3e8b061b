# The paper's ablation on the synthetic LOAF-style preset (docs/reproducing.md):
#   omnidist ablate --config configs/ablations/synth-loaf.yaml
#   omnidist report runs/ablation-synth-loaf
# Keys under `ablation:` are this runner's (the section is free-form in
# configs/default.yaml); seed and threads at the top level apply as usual.
seed: 0
ablation:
  name: synth-loaf
  out: runs/ablation-synth-loaf
  dataset:
    path: datasets/abl-synth-loaf-512-n600        # generated when missing:
    synth: {preset: loaf, n: 600, seed: 0, imgsz: 512, perturb: 1}
  # The CPU budget of configs/ablations/synth-loaf-cpu.yaml (600 AdamW steps
  # per variant at 512 px, ~40 min each on 2 cores; its results are in
  # docs/reproducing.md), here for all four variants. For the paper's budget
  # set train_overrides to [seed=0] (200 epochs, SGD, nominal batch 64).
  train_overrides: [seed=0, data.imgsz=512, train.epochs=20, train.batch=16, train.nbs=16,
                    train.optimizer=adamw, hyp.lr0=0.002, hyp.warmup_bias_lr=0.0,
                    hyp.warmup_epochs=1, hyp.warmup_min_iters=30, train.val_interval=2]
  variants:
    - {name: Y7-w/oDist, folder: y7-wodist, config: configs/experiments/synth-loaf/y7-wodist.yaml}
    - {name: Y7-D, folder: y7-d, config: configs/experiments/synth-loaf/y7-d.yaml}
    - {name: Y7-D-Eq, folder: y7-d-eq, config: configs/experiments/synth-loaf/y7-d-eq.yaml, equirect: true}
    - {name: Y7-D+C, folder: y7-dc, config: configs/experiments/synth-loaf/y7-dc.yaml}
    - {name: Y7-D-Geo, folder: y7-d-geo, config: configs/experiments/synth-loaf/y7-d-geo.yaml}
    - {name: Y7-D-Geo+C, folder: y7-d-geo-c, config: configs/experiments/synth-loaf/y7-d-geo-c.yaml}
  baselines:
    - {name: Y7-Geo, folder: y7-geo, estimator: geometric, boxes_of: Y7-D}
    # Give the official Depth-Anything-V2 weights to score and time Y7-DA2 (docs/metrics.md):
    # depth_model: {arch: vits, weights: models/depth_anything_v2_vits.pth, output: disparity, n_lowest: 20}
    - {name: Y7-DA2, folder: y7-da2, estimator: depth-model, boxes_of: Y7-D, depth_model: {path: ""}}
  eval: {split: test, shift_pp: [0, 1, 5], group_by: auto}
  speed: {imgsz: 1024, iters: 20, warmup: 2}
