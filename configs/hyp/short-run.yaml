# Short runs (up to a few thousand optimizer steps: CPU budgets, smoke runs):
# AdamW at lr 0.002 without the bias-lr warmup, warmup 1 epoch (>= 30 steps).
# YOLOv7's SGD at lr 0.01 with its 1000-step warmup hardly starts in a run this
# short: on the synthetic loaf set at 512 px, 180 SGD steps matched 0 test
# objects, 600 AdamW steps reached mAP@50 ~0.8 (docs/reproducing.md).
# Ultralytics' trainer makes the same switch for runs under 10k iterations
# (optimizer=auto). Pair it with train.nbs = train.batch (one step per batch).
train:
  optimizer: adamw
hyp:
  lr0: 0.002
  warmup_bias_lr: 0.0
  warmup_epochs: 1
  warmup_min_iters: 30
