#!/usr/bin/env bash
# Training throughput of yolov7-tiny on a synthetic preset on this machine:
# images/s (forward + backward + step), time per epoch and where it goes, and
# the loss/metric curve (results.csv of the run).
#   bench/train_synth.sh [preset=loaf] [n_images=160] [imgsz=320] [epochs=3] [threads=all]
set -euo pipefail
cd "$(dirname "$0")/.."
PRESET=${1:-loaf}; N=${2:-160}; IMGSZ=${3:-320}; EPOCHS=${4:-3}; THREADS=${5:-0}
BIN=build/omnidist
[[ -x $BIN ]] || bash scripts/setup.sh
OUT=${BENCH_DIR:-${TMPDIR:-/tmp}/omnidist-bench}
DATA=$OUT/synth-$PRESET-$N-$IMGSZ
[[ -f $DATA/dataset.yaml ]] || "$BIN" synth --preset "$PRESET" --n "$N" --seed 0 --imgsz "$IMGSZ" --out "$DATA" --quiet
rm -rf "$OUT/runs/train-bench"
"$BIN" train --config configs/experiments/quickstart.yaml \
  name=train-bench project="$OUT/runs" data.dataset="$DATA/dataset.yaml" data.imgsz="$IMGSZ" \
  train.epochs="$EPOCHS" threads="$THREADS" log_level=warn
python3 - "$OUT/runs/train-bench/results.csv" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
print(f"\n| epoch | images/s | epoch s | data | forward | loss | backward | step | train loss | val loss | mAP@50 | Abs.Err |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|")
for r in rows:
    f = lambda k: float(r.get(k, "nan") or "nan")
    print(f"| {int(r['epoch'])+1} | {f('images_per_s'):.2f} | {f('time_s'):.1f} | {f('time/data'):.1f} | {f('time/forward'):.1f} "
          f"| {f('time/loss'):.1f} | {f('time/backward'):.1f} | {f('time/step'):.1f} | {f('train/total'):.4f} | {f('val/total'):.4f} "
          f"| {f('metrics/map50'):.3f} | {f('metrics/abs_err'):.2f} |")
PY
