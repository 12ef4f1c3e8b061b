#!/usr/bin/env bash
# What the public API's tests share (ctest fixture api_checkpoint): a
# synthetic still dataset and a short synthetic sequence (64 px), a tiny
# model trained on them for two iterations (yolov7-tiny with the
# camera-height and distance-scale heads), and the command line's own
# results on them, which the tests compare the C++ API, the example consumer
# and the Python module with:
#   cli/detect/detections.jsonl   omnidist detect on data/images/test
#   cli/track/tracks.jsonl        omnidist track on seq/img1 (10 fps)
#   cli/eval/metrics.json         omnidist eval --weights on the test split
#   cli/eval_pred/metrics.json    omnidist eval --predictions (the detections above)
#   settings.env                  the settings those runs used, for the tests to use too
#   tests/api/make_fixture.sh OMNIDIST_EXE OUT_DIR
set -euo pipefail
exe=$1 out=$2
rm -rf "$out"
mkdir -p "$out"
cd "$out"
# An untrained model's scores are low: thresholds far below the defaults give
# every test objects and tracks to compare.
CONF=0.001
# fp32 on every CPU: the runs compared are the same whatever `auto` picks here.
PRECISION=fp32
TRACK="track.high_thresh=0.005 track.low_thresh=0.001 track.new_track_thresh=0.005 track.min_box_area=0 track.filter=range"
cat > settings.env <<SETTINGS
CONF=$CONF
PRECISION=$PRECISION
TRACK="$TRACK"
FPS=10
WEIGHTS=$out/runs/tiny/best.ckpt
IMAGES=$out/data/images/test
FRAMES=$out/seq/img1
DATA=$out/data/dataset.yaml
SETTINGS

"$exe" synth --preset ulm --n 24 --imgsz 64 --seed 3 --supersample 1 --quiet --out data
"$exe" synth --preset boat --sequence --frames 10 --fps 10 --imgsz 64 --seed 5 --supersample 1 --quiet --out seq
"$exe" train name=tiny project=runs data.dataset=data/dataset.yaml data.imgsz=64 data.workers=1 \
  model.cfg=yolov7-tiny model.camera_height=true model.distance_uncertainty=laplace \
  train.batch=4 train.nbs=4 train.epochs=1 train.max_iters=2 hyp.warmup_epochs=0 hyp.warmup_min_iters=0 \
  hyp.mosaic=0 eval.batch=4 train.plots=false
test -f runs/tiny/best.ckpt

w=runs/tiny/best.ckpt
"$exe" detect --weights $w --source data/images/test --out cli/detect --conf $CONF --precision $PRECISION
# shellcheck disable=SC2086  # TRACK is several key=value words
"$exe" track --weights $w --source seq/img1 --out cli/track --no-video --conf $CONF --precision $PRECISION $TRACK
"$exe" eval --weights $w --split test --out cli/eval --precision $PRECISION >/dev/null
"$exe" eval --predictions cli/detect/detections.jsonl --data data/dataset.yaml --split test --out cli/eval_pred >/dev/null
echo "api fixture ready: $(wc -l < cli/detect/detections.jsonl) detections, $(wc -l < cli/track/tracks.jsonl) tracked frames"
