#!/usr/bin/env bash
# int8 inference speed against fp32 (and bf16 where the CPU has it natively)
# in one run (docs/performance.md "int8 inference"): yolov7-tiny and
# yolov7, fused + channels-last, batch 1, forward + NMS, the precisions
# interleaved round by round in one process.
#   bench/int8.sh [threads=2] [sizes="640 1024"]
# Environment: ITERS_TINY (8), ITERS_Y7 (3), PRECISIONS (fp32,int8, plus bf16
# on a CPU with native bf16), BENCH_DIR (${TMPDIR:-/tmp}/omnidist-int8).
# About 2 minutes on an idle 2-core AVX2 machine.
set -euo pipefail
cd "$(dirname "$0")/.."
THREADS=${1:-2}; SIZES=${2:-640 1024}
BIN=build/omnidist
[[ -x $BIN ]] || bash scripts/setup.sh
OUT=${BENCH_DIR:-${TMPDIR:-/tmp}/omnidist-int8}
rm -rf "$OUT"; mkdir -p "$OUT"
if [[ -z ${PRECISIONS:-} ]]; then
  PRECISIONS=fp32,int8
  grep -qw avx512_bf16 /proc/cpuinfo && PRECISIONS=fp32,bf16,int8
fi
echo "# $(date -u '+%F %H:%M UTC')  $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)  threads $THREADS  load $(cut -d' ' -f1-3 /proc/loadavg)"
for m in yolov7-tiny yolov7; do
  iters=${ITERS_TINY:-8}; [[ $m == yolov7 ]] && iters=${ITERS_Y7:-3}
  for s in $SIZES; do
    echo "## $m $s" >> "$OUT/bench.log"
    "$BIN" bench --model "configs/models/$m.yaml" --imgsz "$s" --threads "$THREADS" --iters "$iters" --warmup 1 \
      --fuse --channels-last --precision "$PRECISIONS" >> "$OUT/bench.log"
  done
done
grep -m1 "^precision int8" "$OUT/bench.log" || true
python3 - "$OUT/bench.log" "$PRECISIONS" <<'PY'
import re, sys
rows, cur, name = [], None, None
for line in open(sys.argv[1]):
    if line.startswith("## "):
        cur = {"key": line[3:].strip()}; rows.append(cur)
    elif line.startswith("[fused"):
        v = line[1:line.index("]")].split("+")
        name = v[2] if len(v) > 2 else "fp32"
    elif "forward+nms" in line and cur is not None:
        cur[name] = float(re.search(r"median ([0-9.]+) ms", line).group(1))
precs = sys.argv[2].split(",")
print("\nForward + NMS, batch 1, fused + channels-last, median ms (speed-up over fp32 in the same run):\n")
print("| model | size | " + " | ".join(precs) + " |" + (" int8 vs bf16 |" if "bf16" in precs else ""))
print("|---|---|" + "---|" * (len(precs) + ("bf16" in precs)))
for r in rows:
    m, s = r["key"].split()
    base = r.get("fp32")
    cells = [f"{r[p]:.1f}" + (f" ({base / r[p]:.2f}×)" if p != "fp32" and base else "") for p in precs if p in r]
    extra = f" {r['bf16'] / r['int8']:.2f}× |" if "bf16" in r and "int8" in r else ""
    print(f"| {m} | {s} | " + " | ".join(cells) + " |" + extra)
PY
