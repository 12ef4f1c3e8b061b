# The loaf ablation at a budget that fits a 2-core CPU in ~25 minutes:
# Y7-w/oDist and Y7-D (yolov7-tiny at 512 px, 12 epochs of 15 batches of 16,
# one optimizer step per batch) with Y7-Geo on Y7-D's boxes. At 320 px the
# synthetic LOAF people are ~8 px and a short run detects almost none of them
# (see docs/reproducing.md); at 512 they are ~13 px.
#   omnidist ablate --config configs/ablations/synth-loaf-cpu.yaml
seed: 0
ablation:
  name: synth-loaf-cpu
  out: runs/ablation-synth-loaf-cpu
  dataset:
    path: datasets/abl-synth-loaf-512
    synth: {preset: loaf, n: 300, seed: 0, imgsz: 512, perturb: 1}
  train_overrides: [seed=0, data.imgsz=512, train.epochs=12, train.batch=16, train.nbs=16,
                    hyp.warmup_epochs=1, hyp.warmup_min_iters=30]
  variants:
    - {name: Y7-w/oDist, folder: y7-wodist, config: configs/experiments/synth-loaf/y7-wodist.yaml}
    - {name: Y7-D, folder: y7-d, config: configs/experiments/synth-loaf/y7-d.yaml}
  baselines:
    - {name: Y7-Geo, folder: y7-geo, estimator: geometric, boxes_of: Y7-D}
  eval: {split: test, shift_pp: [0, 1, 5], group_by: auto}
  speed: {imgsz: 1024, iters: 3, warmup: 1}
