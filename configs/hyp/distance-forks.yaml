# Where the paper is silent it trains with "YOLOv7's defaults"; the group's
# published distance code (the `distance_network` forks) then decides:
#   loss_ota: 0   their distance hyp files: 3-positive assignment (their OTA
#                 path does not carry the distance channel)
#   grad_clip 0   official train.py and the forks clip nothing
# Every paper experiment file (configs/experiments/synth-*/, the quickstart)
# and so every ablation inherits this; OTA (hyp.loss_ota=1) and clipping
# (train.grad_clip=10) stay options. docs/training.md compares the two.
hyp:
  loss_ota: 0
train:
  grad_clip: 0.0
