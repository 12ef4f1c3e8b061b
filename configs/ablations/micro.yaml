# A micro-ablation for tests and smoke runs (tests/engine/test_ablation.cpp):
# a handful of 64 px synthetic boat images (two conditions), yolov7-tiny at
# 64 px, one epoch of two batches, speed at 64 px. Not a measurement.
seed: 0
threads: 0   # all cores, or $OMP_NUM_THREADS (1 per test under ctest)
ablation:
  name: micro
  out: runs/ablation-micro
  dataset:
    path: datasets/abl-micro
    synth: {preset: boat, n: 30, seed: 1, imgsz: 64, perturb: 1}
  train_overrides: [seed=0, data.imgsz=64, train.epochs=1, train.max_iters=2, train.batch=4, train.nbs=4,
                    hyp.warmup_epochs=0, hyp.warmup_min_iters=1, train.plots=false, data.workers=1, eval.batch=4]
  variants:
    - {name: Y7-w/oDist, folder: y7-wodist, config: configs/experiments/synth-boat/y7-wodist.yaml}
    - {name: Y7-D, folder: y7-d, config: configs/experiments/synth-boat/y7-d.yaml}
    - {name: Y7-D-Eq, folder: y7-d-eq, config: configs/experiments/synth-boat/y7-d-eq.yaml, equirect: true}
  baselines:
    - {name: Y7-Geo, folder: y7-geo, estimator: geometric, boxes_of: Y7-D}
    - {name: Y7-DA2, folder: y7-da2, estimator: depth-model, boxes_of: Y7-D, depth_model: {path: ""}}
  eval: {split: test, shift_pp: [0, 1, 5], group_by: auto}
  speed: {imgsz: 64, iters: 1, warmup: 0}
  tracking:   # every fisheye variant tracks this short boat sequence (docs/tracking.md)
    bins: [0, 100, 200, 300]
    sequences:
      - {name: boat-seq, path: datasets/abl-micro-seq, synth: {preset: boat, frames: 6, fps: 5, imgsz: 64, seed: 1}}
      - {name: boat-steady, path: datasets/abl-micro-seq-steady,
         synth: {preset: boat, frames: 6, fps: 5, imgsz: 64, seed: 1, camera_motion: 0}}
