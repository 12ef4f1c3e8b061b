# OmniDist defaults. Every option exists here once, with its default and what
# it does; experiment files override only what they change (`base:` chains
# them) and the command line overrides last (`train.epochs=50`). A key that is
# not listed here is an error. A section whose default is `{}` is free-form.

name: run                 # run folder name: <project>/<name>/
project: runs             # parent folder of run folders
seed: 0                   # seeds torch, the loader and augmentation
threads: 0                # intra-op threads; 0 = all cores
device: auto              # auto | cpu | cuda | cuda:N
precision: auto           # inference (eval, detect, Predictor, ablation speed): auto (bf16 where the CPU/GPU has native bf16, else fp32) | fp32 | bf16 | fp16 (CUDA) | int8 (CPU, calibrated: quant.*)
precision_fp32_stem: 2    # bf16/fp16 inference: the first N layers (the stem, which sees the raw image) stay fp32; 0 = none (docs/performance.md)
log_level: info           # trace | debug | info | warn | error

data:
  dataset: ""             # path to a dataset.yaml (see docs/datasets.md)
  imgsz: 512              # letterbox size (multiple of the largest stride)
  workers: 2              # loader threads
  prefetch: 4             # batches decoded ahead
  cache: false            # keep decoded images in RAM
  train_split: train
  val_split: val
  max_images: 0           # use only the first N images of each split (0 = all)

model:
  cfg: configs/models/yolov7-tiny.yaml   # official YOLOv7 model YAML schema
  nc: 0                   # number of classes; 0 = len(dataset names)
  distance: true          # distance output per anchor
  camera_height: false    # per-image camera-height head
  d_max: 0                # distance normalisation range (m); 0 = dataset's d_max
  dist_norm: linear       # linear: d/d_max | log: log(d+1)/log(d_max+1); targets beyond d_max clip to 1
  h_max: 10               # camera-height range (m) of the height head
  distance_head: learned  # learned (the paper) | geometric_prior: d = d_prior*exp(s*tanh(o)) on the foot-point prior (docs/model.md)
  prior_log_range: 1.0    # s of geometric_prior: the correction spans x e^-s .. x e^s
  prior_height: nominal   # geometric_prior's camera height: nominal (calibration.yaml) | predicted (needs camera_height)
  prior_polar: false      # geometric_prior: feed the foot point's polar position (radius, angle) to the correction
  distance_uncertainty: none  # none | laplace | gaussian: one more output per anchor, the distance's scale (docs/model.md)
  weights: ""             # initialise from our checkpoint or an official dict (.pt)
  weights_partial: false  # true: train on when model.weights lacks some of the model's tensors (left at init)
  weights_nc: -1          # class count of a model.weights dict that does not record its head layout (-1: the file says)

hyp:                      # YOLOv7 hyp.scratch.p5 defaults plus the distance terms
  lr0: 0.01               # initial learning rate
  lrf: 0.1                # final lr = lr0 * lrf
  momentum: 0.937         # SGD momentum / Adam beta1
  weight_decay: 0.0005    # on conv/linear weights only, scaled by batch*accumulate/nbs
  warmup_epochs: 3.0      # warmup = max(warmup_epochs * batches, warmup_min_iters)
  warmup_min_iters: 1000
  warmup_momentum: 0.8
  warmup_bias_lr: 0.1
  box: 0.05               # absolute loss gains (YOLOv7 style)
  cls: 0.3
  obj: 0.7
  dist: 0.05              # L1 distance gain
  dist_nll: detached      # with model.distance_uncertainty: detached (L1 on the mean + NLL for the scale) | beta (beta-NLL)
  dist_nll_beta: 0.5      # beta of dist_nll: beta
  height: 0.05            # L1 camera-height gain
  dist_fraction: -1       # >= 0: the distance term takes this fraction of the total weight (paper: 1/3)
  height_fraction: -1     # >= 0: the height term's fraction (paper Y7-D+C: 1/6 and dist 1/6)
  cls_pw: 1.0             # positive weights of the BCE terms
  obj_pw: 1.0
  iou_t: 0.2              # (kept for YOLOv7 compatibility; the assigner uses anchor_t)
  anchor_t: 4.0           # anchor-target ratio threshold
  gr: 1.0                 # objectness target of a positive: (1-gr) + gr*IoU (YOLOv7 model.gr)
  fl_gamma: 0.0           # focal loss gamma (0 = plain BCE)
  label_smoothing: 0.0
  loss_ota: 1             # 1 = OTA assignment (official YOLOv7), 0 = 3-positive (the distance forks, the paper's files)
  hsv_h: 0.015            # HSV jitter gains
  hsv_s: 0.7
  hsv_v: 0.4
  # Geometric augmentation defaults are fisheye-safe, as in the paper: rotation
  # about the principal point and flips on; YOLOv7's scale/translate/shear/
  # perspective/mosaic exist but are off (configs/hyp/p5.yaml turns them on).
  rotate: 180.0           # fisheye rotation about the principal point, +/- degrees (180 = any angle)
  degrees: 0.0            # YOLOv7 random-affine rotation (about the principal point)
  translate: 0.0
  scale: 0.0
  shear: 0.0
  perspective: 0.0
  flipud: 0.5             # flip about the principal point's horizontal line
  fliplr: 0.5             # flip about the principal point's vertical line
  mosaic: 0.0             # probability of a 4-image mosaic
  roll: 0.0               # equirectangular azimuth roll probability

train:
  epochs: 300
  batch: 16
  nbs: 64                 # nominal batch: gradients accumulate to ~64 images
  optimizer: sgd          # sgd (Nesterov) | adam | adamw
  scheduler: cosine       # cosine (one-cycle) | linear
  ema: true               # exponential moving average of the weights
  ema_decay: 0.9999
  ema_tau: 2000
  precision: auto         # forward/backward: auto (bf16 where the CPU/GPU has native bf16, else fp32) | fp32 | bf16 | fp16 (CUDA, loss-scaled); weights, optimizer, EMA, loss stay fp32
  precision_mode: auto    # how bf16/fp16 runs: copy (a bf16 copy of the fp32 master weights does forward+backward; 1.46x fp32 at 320 px batch 8 on AVX512-BF16) | autocast (fp32 weights under autocast; 1.26x there) | auto (copy on the CPU, autocast on CUDA)
  channels_last: true     # NHWC weights and inputs (oneDNN: ~25% faster training on CPU)
  grad_clip: 10.0         # max gradient norm; 0 = off (official YOLOv7 and the distance forks: off)
  freeze_bn: false        # BatchNorm in eval mode while training (frozen running statistics)
  trainable: auto         # all | new (train only what model.weights left at init, hold the rest: fine-tuning into an interval or height head keeps the detector) | auto (new when model.weights is an OmniDist checkpoint that set all but extra head rows, else all)
  patience: 100           # early stop after this many epochs without better fitness
  val_interval: 1         # validate every N epochs
  fitness_dist_weight: 0.0 # fitness += w * (1 - min(1, abs_err / d_max))
  max_bad_steps: 20       # NaN/inf losses tolerated before the run stops
  max_iters: 0            # stop each epoch after N iterations (0 = full epoch; for smoke tests)
  save_period: 0          # also keep epoch_N.ckpt every N epochs (0 = off)
  plots: true             # run-folder pictures: results.png, labels.jpg, train/val batch mosaics, confusion matrix, P/R/F1/PR curves
  tensorboard: true       # events.out.tfevents.* in the run folder (tensorboard --logdir <project>)
  exist_ok: false         # reuse <project>/<name>; false = number a taken name (name2, name3, ...)
  best_precision: fp32    # weights of the inference-only best.ckpt: fp32 | fp16 (half the size)

eval:
  conf: 0.001             # confidence threshold for mAP: keeps score > conf, in [0, 1)
  iou: 0.65               # NMS IoU: drops IoU > iou with a kept box, in [0, 1] (1 = no suppression)
  max_det: 300
  multi_label: true
  match_iou: 0.5          # IoU a detection must exceed to count as matched (distance errors), in [0, 1)
  distance: learned       # learned | geometric | depth-model
  distance_bins: []       # bin edges in metres; [] = 5 equal bins up to d_max
  batch: 8
  shift_pp: 0             # shift the image by N px along x before inference
  group_by: ""            # meta column to group errors by (e.g. condition)
  interval_level: 0.9     # nominal coverage of the calibrated distance intervals shown and written (detect, track, eval)
  interval_groups: none   # none: one conformal quantile for every object | distance: one per bin of the predicted distance (eval.distance_bins; Mondrian), the overall one where a bin has too few pairs for a level
  depth_model: {}         # the depth-model estimator: {arch: vits, weights: FILE.pth} (native Depth-Anything-V2) or {path: FILE.pt} (TorchScript); docs/metrics.md

detect:
  conf: 0.25              # as eval.conf, in [0, 1)
  iou: 0.45               # as eval.iou, in [0, 1]
  max_det: 300
  fuse: true

quant:                    # int8 inference (precision: int8; docs/performance.md "int8 inference")
  calib_images: 32        # training-split images the activation ranges are calibrated on, when the checkpoint holds no calibration (omnidist quantize stores one)
  method: mse             # clip of each convolution's input range: max (the largest |x| seen) | percentile (of |x|) | mse (the clip with the least expected squared quantization error)
  percentile: 99.99       # method percentile: the |x| percentile clipped to, in (0, 100]
  fp32_stem: 1            # leading layers left fp32 in int8 (layer 0 sees the raw image); 0 = every Conv / RepConv in int8

track:                    # omnidist track (docs/tracking.md): ByteTrack's association, the range filtered per track
  high_thresh: 0.5        # detections scoring above this are matched first (and may start tracks)
  low_thresh: 0.1         # above this (and not above high_thresh): the second stage, for tracks already held
  new_track_thresh: -1    # a detection left unmatched that scores at least this starts a track; -1 = high_thresh + 0.1 (as ByteTrack's det_thresh)
  match_thresh: 0.8       # first stage: a pair costs 1 - IoU*score and is made only below this
  buffer: 30              # frames (at 30 fps; scaled by the frame rate) a lost track is kept to be found again
  fuse_score: true        # first-stage cost 1 - IoU*score (false: 1 - IoU)
  range_sigma: 0.3        # distance measurement sigma (m) of a detection scoring 1 ...
  range_sigma_rel: 0.05   # ... plus this fraction of the distance; divided by the score (>= 0.1)
  range_accel: 2.0        # white acceleration noise of the range (m/s^2): how quickly the range rate may change
  range_velocity_sigma: 3.0  # initial range-rate uncertainty (m/s)
  filter: auto            # per track: ground (position and velocity on the ground plane, from the distance and the foot point's azimuth through the calibration) | range (the range alone, range_accel) | auto (ground when a calibration is known, else range)
  ground_accel: 1.5       # ground filter: white acceleration noise per axis (m/s^2)
  ground_accel_per_class: []  # the same per class index (e.g. [1.0, 2.0]); classes past the list use ground_accel
  ground_velocity_sigma: 5.0  # ground filter: initial velocity uncertainty per axis (m/s)
  ground_velocity_sigma_per_class: []  # the same per class index; classes past the list use ground_velocity_sigma
  azimuth_sigma: 0.01     # azimuth measurement sigma (rad) of a detection scoring 1 ...
  azimuth_sigma_box: 0.05 # ... plus this times the box size over its foot point's distance (px) from the principal point; divided by the score
  gate: 9.21              # validation gate on the ground filter's innovation (squared Mahalanobis distance; 9.21 = chi^2 2-dof 99 %): a measurement outside it updates less; 0 = no gate
  gate_reset: 3           # measurements outside the gate in a row that restart a track's ground state from the latest; 0 = never
  foot_range_classes: []  # ground filter: class indices whose range also takes the foot point's ground distance through the calibration (the geometric baseline's), fused by inverse variance with the detection's
  foot_sigma_box: 0.05    # ... its sigma: the change of that distance when the foot point moves this fraction of the box size along its radius ...
  foot_sigma_rel: 0.08    # ... plus this fraction of it; divided by the score
  smooth: false           # offline: tracks.txt / tracks.jsonl from the Rauch-Tung-Striebel smoother (every estimate uses the whole track, before and after it); the overlay and live use stay online
  fps: 0                  # frames per second of a folder of frames (0: 10); a video's own fps otherwise
  min_box_area: 10        # tracks with a smaller box (px^2) are not written

distributed:
  backend: auto           # auto | gloo | nccl
  nproc: 1               # data-parallel processes on this machine (`train --nproc N` sets it)
  timeout_s: 300
  sync_bn: false

ablation: {}              # used by `omnidist ablate` files
