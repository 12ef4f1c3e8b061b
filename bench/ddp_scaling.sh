#!/usr/bin/env bash
# Data-parallel scaling on this machine: the same training (global batch 16)
# with 1 process × T threads and with 2 processes × T/2 threads (Gloo on
# loopback); prints images/s of each and the ratio.
#   bench/ddp_scaling.sh [n_images=96] [imgsz=256] [epochs=1]
set -euo pipefail
cd "$(dirname "$0")/.."
N=${1:-96}; IMGSZ=${2:-256}; EPOCHS=${3:-1}
BIN=build/omnidist
[[ -x $BIN ]] || bash scripts/setup.sh
OUT=${BENCH_DIR:-${TMPDIR:-/tmp}/omnidist-bench}
DATA=$OUT/synth-loaf-$N-$IMGSZ
[[ -f $DATA/dataset.yaml ]] || "$BIN" synth --preset loaf --n "$N" --seed 0 --imgsz "$IMGSZ" --out "$DATA" --quiet
CORES=$(nproc)
run() {  # name nproc threads
  rm -rf "$OUT/runs/$1"
  "$BIN" train --config configs/experiments/quickstart.yaml --nproc "$2" name="$1" project="$OUT/runs" \
    data.dataset="$DATA/dataset.yaml" data.imgsz="$IMGSZ" data.workers=1 train.epochs="$EPOCHS" \
    train.ema=false threads="$3" log_level=warn 2>/dev/null
  python3 -c "import csv,sys; r=list(csv.DictReader(open(sys.argv[1]))); print(sum(float(x['images_per_s']) for x in r)/len(r))" \
    "$OUT/runs/$1/results.csv"
}
A=$(run ddp-1 1 "$CORES")
B=$(run ddp-2 2 $((CORES / 2 > 0 ? CORES / 2 : 1)))
python3 - "$A" "$B" "$CORES" <<'PY'
import sys
a, b, c = float(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
print(f"| processes × threads | images/s |\n|---|---|\n| 1 × {c} | {a:.2f} |\n| 2 × {max(1, int(c)//2)} | {b:.2f} |")
print(f"scaling 2 vs 1 process: {b / a:.2f}x")
PY
