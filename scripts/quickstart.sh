#!/usr/bin/env bash
# The main job on the built-in default: set up, generate a small synthetic
# fisheye dataset, train a tiny model briefly, evaluate it and print the tables.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
BIN=build/omnidist
have() { "$BIN" --help 2>/dev/null | grep -q "^  $1 "; }
DATA=datasets/quickstart-loaf
if have synth; then
  [[ -f $DATA/dataset.yaml ]] || "$BIN" synth --preset loaf --n 240 --seed 0 --imgsz 320 --out "$DATA"
else
  echo "[quickstart] 'synth' has not landed yet"; exit 0
fi
if have train; then
  "$BIN" train --config configs/experiments/quickstart.yaml
else
  echo "[quickstart] 'train' has not landed yet"; exit 0
fi
