#!/usr/bin/env bash
# The main job on the built-in default: set up, generate a small synthetic
# fisheye dataset, train a tiny YOLOv7 with the distance head briefly, score it
# and the geometric baseline on the test split, and print the paper's tables.
#   extra arguments go to `omnidist ablate` (e.g. train.epochs=30)
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_TARGETS=omnidist_cli bash scripts/setup.sh   # the command only; scripts/test.sh builds the tests
BIN=build/omnidist
"$BIN" ablate --config configs/ablations/quickstart.yaml "$@"
"$BIN" report runs/ablation-quickstart --format md,tex,csv > /dev/null
REPORT=$(ls -d runs/ablation-quickstart/report 2>/dev/null || echo runs/ablation-quickstart)
cat "$REPORT/tables.md"
echo
echo "[quickstart] tables: $REPORT/tables.{md,tex}, CSVs and index.html; run folders under runs/ablation-quickstart/"
