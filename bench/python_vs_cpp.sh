#!/usr/bin/env bash
# OmniDist's forward pass against the Python reference (bench/python_reference.py:
# the official PyTorch modules and decode on the same model YAML), same machine,
# same threads, rounds interleaved so that a noisy machine hits both sides alike.
#   bench/python_vs_cpp.sh [MODEL=configs/models/yolov7-tiny.yaml] [IMGSZ=640] [THREADS=2] [ROUNDS=3] [ITERS=10] [BUILD=build]
# Per round and variant (unfused / fused, NCHW): both medians and the ratio
# python/omnidist (> 1 = OmniDist faster); then OmniDist's fused channels-last.
# Needs /usr/bin/python3 with torch (Debian: python3-torch) and PyYAML.
set -euo pipefail
model=${1:-configs/models/yolov7-tiny.yaml}
sz=${2:-640}
th=${3:-2}
rounds=${4:-3}
iters=${5:-10}
build=${6:-build}
py=/usr/bin/python3
export OMP_NUM_THREADS=$th
cpp_ms() {  # forward median (ms) of omnidist bench
  "$build/omnidist" bench --model "$model" --nc 80 --no-distance --imgsz "$sz" --threads "$th" \
      --iters "$iters" --warmup 2 "$@" | awk '$1 == "forward" {print $3; exit}'
}
py_ms() {
  "$py" bench/python_reference.py --model "$model" --nc 80 --imgsz "$sz" --threads "$th" \
      --iters "$iters" --warmup 2 "$@" | awk '$1 == "forward" {print $3}'
}
echo "model $model  imgsz $sz  threads $th  iters $iters  rounds $rounds  (forward, batch 1, fp32, ms)"
printf "%-6s %-22s %10s %10s %8s\n" round variant python omnidist ratio
for r in $(seq 1 "$rounds"); do
  for v in unfused fused; do
    flag=(); [[ $v == fused ]] && flag=(--fuse)
    p=$(py_ms "${flag[@]}")
    c=$(cpp_ms "${flag[@]}")
    printf "%-6s %-22s %10s %10s %8.2f\n" "$r" "$v NCHW" "$p" "$c" "$(awk -v p="$p" -v c="$c" 'BEGIN {print p / c}')"
  done
  p=$(py_ms --fuse --channels-last)
  c=$(cpp_ms --fuse --channels-last)
  printf "%-6s %-22s %10s %10s %8.2f\n" "$r" "fused channels-last" "$p" "$c" "$(awk -v p="$p" -v c="$c" 'BEGIN {print p / c}')"
done
