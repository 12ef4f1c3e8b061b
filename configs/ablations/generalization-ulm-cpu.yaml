# The generalization study (docs/reproducing.md "Generalization"):
# train on one rig range of the synthetic ULM preset, test on that range and
# on rigs outside it, which only a generator with exact ground truth can make.
#   omnidist ablate --config configs/ablations/generalization-ulm-cpu.yaml
#   scripts/generalization.sh        # also scores every model on the out-of-range sets
# Train range: camera height uniform in 2-4 m (nominal 3 m in calibration.yaml),
# the preset's Kannala-Brandt lens, tilt and principal-point jitter. The budget
# is the quickstart's recipe (320 px, 300 images of which 240 train, 12 epochs
# of 15 batches of 16 = 180 AdamW steps, yolov7-tiny; ~3 min per training on
# 2 cores), the same for every variant; Y7-Geo is scored on Y7-D's boxes.
seed: 0
ablation:
  name: generalization-ulm-cpu
  out: runs/ablation-generalization-ulm-cpu
  dataset:
    path: datasets/gen-ulm-h2-4-320
    synth: {preset: ulm, n: 300, seed: 0, imgsz: 320, perturb: 1, height_range: [2, 4]}
  train_overrides: [seed=0, data.imgsz=320, train.epochs=12, train.batch=16, train.nbs=16,
                    train.optimizer=adamw, hyp.lr0=0.002, hyp.warmup_bias_lr=0.0,
                    hyp.warmup_epochs=1, hyp.warmup_min_iters=30, train.val_interval=4]
  variants:
    - {name: Y7-D, folder: y7-d, config: configs/experiments/synth-ulm/y7-d.yaml}
    - {name: Y7-D-Geo, folder: y7-d-geo, config: configs/experiments/synth-ulm/y7-d-geo.yaml}
    - {name: Y7-D+C, folder: y7-dc, config: configs/experiments/synth-ulm/y7-dc.yaml}
    - {name: Y7-D-Geo+C, folder: y7-d-geo-c, config: configs/experiments/synth-ulm/y7-d-geo-c.yaml}
    # Polar inputs for the hybrid head (model.prior_polar), measured here:
    - {name: Y7-D-Geo-polar, folder: y7-d-geo-polar, config: configs/experiments/synth-ulm/y7-d-geo-polar.yaml}
  baselines:
    - {name: Y7-Geo, folder: y7-geo, estimator: geometric, boxes_of: Y7-D}
  eval: {split: test, shift_pp: [0, 5], group_by: none}
  speed: {enabled: false}
# Out-of-range test sets (scripts/generalization.sh makes and scores them):
#   omnidist synth --preset ulm --n 100 --seed 1 --imgsz 320 --height-range 5,7 --out datasets/gen-ulm-h5-7-320
#   omnidist synth --preset ulm --n 100 --seed 2 --imgsz 320 --height-range 2,4 --lens stereographic --out datasets/gen-ulm-stereo-320
