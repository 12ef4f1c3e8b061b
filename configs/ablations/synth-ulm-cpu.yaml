# The ULM360-style ablation at the quickstart's CPU budget (~15 minutes on 2
# cores): Y7-w/oDist, Y7-D and Y7-D+C (yolov7-tiny at 320 px, 12 epochs of 15
# batches of 16, AdamW as configs/hyp/short-run.yaml) and Y7-Geo on Y7-D's
# boxes, on the quickstart's dataset.
#   omnidist ablate --config configs/ablations/synth-ulm-cpu.yaml
seed: 0
ablation:
  name: synth-ulm-cpu
  out: runs/ablation-synth-ulm-cpu
  dataset:
    path: datasets/quickstart-ulm
    synth: {preset: ulm, n: 300, seed: 0, imgsz: 320, perturb: 1}
  train_overrides: [seed=0, data.imgsz=320, train.epochs=12, train.batch=16, train.nbs=16,
                    train.optimizer=adamw, hyp.lr0=0.002, hyp.warmup_bias_lr=0.0,
                    hyp.warmup_epochs=1, hyp.warmup_min_iters=30]
  variants:
    - {name: Y7-w/oDist, folder: y7-wodist, config: configs/experiments/synth-ulm/y7-wodist.yaml}
    - {name: Y7-D, folder: y7-d, config: configs/experiments/synth-ulm/y7-d.yaml}
    - {name: Y7-D+C, folder: y7-dc, config: configs/experiments/synth-ulm/y7-dc.yaml}
  baselines:
    - {name: Y7-Geo, folder: y7-geo, estimator: geometric, boxes_of: Y7-D}
  eval: {split: test, shift_pp: [0, 1, 5], group_by: auto}
  speed: {imgsz: 1024, iters: 10, warmup: 2}
