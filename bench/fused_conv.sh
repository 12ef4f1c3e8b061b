#!/usr/bin/env bash
# The fused conv + activation inference path (model/fused_conv.hpp;
# docs/performance.md "Fused convolution + activation"), in one run: yolov7-tiny
# and yolov7, fused + channels-last, batch 1, fp32 and bf16, each with the
# oneDNN primitive (conv + bias + activation post-op) and with LibTorch's
# conv2d followed by the activation, interleaved round by round in one
# process; then one profiled forward per variant (top-level ops).
#   bench/fused_conv.sh [threads=2] [sizes="640 1024"]
# Environment: ITERS_TINY (8), ITERS_Y7 (3), BENCH_DIR (${TMPDIR:-/tmp}/omnidist-fused-conv).
# About 3 minutes on an idle 2-core AVX512-BF16 machine.
set -euo pipefail
cd "$(dirname "$0")/.."
THREADS=${1:-2}; SIZES=${2:-640 1024}
BIN=build/omnidist
[[ -x $BIN ]] || bash scripts/setup.sh
OUT=${BENCH_DIR:-${TMPDIR:-/tmp}/omnidist-fused-conv}
rm -rf "$OUT"; mkdir -p "$OUT"
echo "# $(date -u '+%F %H:%M UTC')  $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)  threads $THREADS  load $(cut -d' ' -f1-3 /proc/loadavg)"
for m in yolov7-tiny yolov7; do
  iters=${ITERS_TINY:-8}; [[ $m == yolov7 ]] && iters=${ITERS_Y7:-3}
  for s in $SIZES; do
    echo "## $m $s" >> "$OUT/bench.log"
    prof=(); [[ $s == ${SIZES%% *} ]] && prof=(--profile "$OUT/prof-$m")
    "$BIN" bench --model "configs/models/$m.yaml" --imgsz "$s" --threads "$THREADS" --iters "$iters" --warmup 1 \
      --fuse --channels-last --precision fp32,bf16 --fused-act both "${prof[@]}" >> "$OUT/bench.log"
  done
done
grep -m1 "fused conv" "$OUT/bench.log"
python3 - "$OUT/bench.log" <<'PY'
import re, sys
rows, cur, name = [], None, None
for line in open(sys.argv[1]):
    if line.startswith("## "):
        cur = {"key": line[3:].strip()}; rows.append(cur)
    elif line.startswith("[fused"):
        name = line[1:line.index("]")]
    elif "forward+nms" in line and cur is not None:
        cur[name] = float(re.search(r"median ([0-9.]+) ms", line).group(1))
print("\nForward + NMS, batch 1, fused + channels-last, median ms (speed-up of the fused primitive):\n")
print("| model | size | fp32 separate | fp32 fused | bf16 separate | bf16 fused | bf16 fused vs fp32 fused |")
print("|---|---|---|---|---|---|---|")
for r in rows:
    m, s = r["key"].split()
    g = lambda k: r.get("fused+channels-last" + k, float("nan"))
    f32s, f32, b16s, b16 = g("+separate-act"), g(""), g("+bf16+separate-act"), g("+bf16")
    print(f"| {m} | {s} | {f32s:.1f} | {f32:.1f} ({f32s/f32:.2f}x) | {b16s:.1f} | {b16:.1f} ({b16s/b16:.2f}x) | {f32/b16:.2f}x |")
PY
for m in yolov7-tiny yolov7; do
  python3 bench/profile_summary.py "$OUT/prof-$m/fused+channels-last+bf16+separate-act.json" \
    "$OUT/prof-$m/fused+channels-last+bf16.json" 2>/dev/null | head -n 30
done
