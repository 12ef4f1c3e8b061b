#!/usr/bin/env bash
# The synthetic LOAF ablation, all four variants, at the CPU budget of
# configs/ablations/synth-loaf-cpu.yaml (~40 min a variant on 2 cores; docs/reproducing.md).
# Generates datasets/abl-synth-loaf-512-n600 (+ its equirect twin) when missing, trains
# the four variants that are not finished (a killed run resumes), evaluates,
# scores Y7-Geo/Y7-DA2, times 1024x1024 inference and writes the report.
#   bench/ablation_loaf.sh [BUILD_DIR] [key=value ...]
# Runs in the background friendly way: nohup bench/ablation_loaf.sh > abl.log 2>&1 &
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${1:-build}
[ $# -gt 0 ] && shift
OMNIDIST="$BUILD/omnidist"
[ -x "$OMNIDIST" ] || { echo "no $OMNIDIST: build first (ninja -C $BUILD omnidist)" >&2; exit 1; }
start=$(date +%s)
# ablate ends by writing the report into <ablation.out>/report/ (re-make it with `omnidist report DIR`).
"$OMNIDIST" ablate --config configs/ablations/synth-loaf.yaml "$@"
echo "ablation + report: $(( $(date +%s) - start )) s wall; tables in <ablation.out>/report/ (default runs/ablation-synth-loaf/report/)"
