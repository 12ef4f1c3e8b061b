# Y7-D-Geo against Y7-D on the loaf CPU budget (docs/reproducing.md,
# "Geometric-prior head"): the same data, overrides and 600 AdamW steps as
# configs/ablations/synth-loaf-cpu.yaml, with Y7-Geo scored on the boxes of
# each distance model.
#   omnidist ablate --config configs/ablations/synth-loaf-cpu-geoprior.yaml
# The two trainings are independent; on 2 cores they may run side by side:
#   omnidist ablate --config ... --only Y7-D threads=1 &
#   omnidist ablate --config ... --only Y7-D-Geo threads=1; wait
#   omnidist ablate --config ...          # evaluations, baselines, report
seed: 0
ablation:
  name: synth-loaf-cpu-geoprior
  out: runs/ablation-synth-loaf-cpu-geoprior
  dataset:
    path: datasets/abl-synth-loaf-512-n600
    synth: {preset: loaf, n: 600, seed: 0, imgsz: 512, perturb: 1}
  train_overrides: [seed=0, data.imgsz=512, train.epochs=20, train.batch=16, train.nbs=16,
                    train.optimizer=adamw, hyp.lr0=0.002, hyp.warmup_bias_lr=0.0,
                    hyp.warmup_epochs=1, hyp.warmup_min_iters=30, train.val_interval=2]
  variants:
    - {name: Y7-D, folder: y7-d, config: configs/experiments/synth-loaf/y7-d.yaml}
    - {name: Y7-D-Geo, folder: y7-d-geo, config: configs/experiments/synth-loaf/y7-d-geo.yaml}
  baselines:
    - {name: Y7-Geo, folder: y7-geo, estimator: geometric, boxes_of: Y7-D}
    - {name: Y7-Geo-on-D-Geo, folder: y7-geo-on-geo, estimator: geometric, boxes_of: Y7-D-Geo}
  eval: {split: test, shift_pp: [0, 1, 5], group_by: auto}
  speed: {imgsz: 1024, iters: 10, warmup: 2}
