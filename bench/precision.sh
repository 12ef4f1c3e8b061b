#!/usr/bin/env bash
# fp32 against bf16 on this machine, in one run (docs/performance.md):
#  1. inference, fused + channels-last, batch 1, random weights and input:
#     yolov7-tiny and yolov7 at 640 and 1024, forward and forward + NMS; each
#     model/size times fp32, bf16 (model cast) and bf16 under autocast
#     interleaved round by round in one process, so their ratios hold on a
#     loaded machine;
#  2. training images/s (loader included: the epoch's wall time) of yolov7-tiny
#     on a synthetic ULM set, quickstart recipe, 320 px batch 8 and 512 px
#     batch 16: fp32, bf16 (train.precision_mode=copy: a bf16 working copy of
#     the fp32 masters, the CPU default) and bf16 under autocast
#     (precision_mode=autocast); the second epoch is reported (the first
#     includes oneDNN's kernel creation).
#   bench/precision.sh [threads=2] [rounds=1]
# Environment: ITERS_TINY (5), ITERS_Y7 (3), TRAIN_ITERS (10 batches per epoch),
# BENCH_DIR (${TMPDIR:-/tmp}/omnidist-precision), SKIP_TRAIN=1, SKIP_INFER=1. About 10
# minutes on an idle 2-core AVX512-BF16 machine.
set -euo pipefail
cd "$(dirname "$0")/.."
THREADS=${1:-2}; ROUNDS=${2:-1}
BIN=build/omnidist
[[ -x $BIN ]] || bash scripts/setup.sh
OUT=${BENCH_DIR:-${TMPDIR:-/tmp}/omnidist-precision}
mkdir -p "$OUT"
ITERS_TINY=${ITERS_TINY:-5}; ITERS_Y7=${ITERS_Y7:-3}; TRAIN_ITERS=${TRAIN_ITERS:-10}
echo "# $(date -u '+%F %H:%M UTC')  $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)  threads $THREADS  load $(cut -d' ' -f1-3 /proc/loadavg)"

if [[ -z ${SKIP_INFER:-} ]]; then
  : > "$OUT/infer.log"
  for spec in "yolov7-tiny 640 $ITERS_TINY" "yolov7-tiny 1024 $ITERS_TINY" "yolov7 640 $ITERS_Y7" "yolov7 1024 $ITERS_Y7"; do
    set -- $spec
    echo "## $1 $2" >> "$OUT/infer.log"
    "$BIN" bench --model "configs/models/$1.yaml" --imgsz "$2" --threads "$THREADS" --iters "$3" --warmup 1 \
      --fuse --channels-last --precision fp32,bf16,bf16-autocast >> "$OUT/infer.log"
  done
  python3 - "$OUT/infer.log" <<'PY'
import re, sys
rows, cur, name = [], None, None
for line in open(sys.argv[1]):
    if line.startswith("## "):
        cur = {"key": line[3:].strip()}; rows.append(cur)
    elif re.match(r"^\[(un)?fused", line):
        name = line[1:line.index("]")]
    elif "median" in line and cur is not None:
        ms = float(re.search(r"median ([0-9.]+) ms", line).group(1))
        kind = "fwd" if line.strip().startswith("forward ") else "nms"
        prec = "bf16a" if "autocast" in name else ("bf16" if "bf16" in name else "fp32")
        cur[(prec, kind)] = ms
print("\nInference, batch 1, fused + channels-last, median ms (speed-up over fp32):\n")
print("| model | size | fp32 fwd | bf16 fwd | fp32 fwd+NMS | bf16 fwd+NMS | bf16 autocast fwd+NMS |")
print("|---|---|---|---|---|---|---|")
for r in rows:
    m, s = r["key"].split()
    f = lambda p, k: r.get((p, k), float("nan"))
    x = lambda p, k: f("fp32", k) / f(p, k)
    print(f"| {m} | {s} | {f('fp32','fwd'):.1f} | {f('bf16','fwd'):.1f} ({x('bf16','fwd'):.2f}x) | {f('fp32','nms'):.1f} "
          f"| {f('bf16','nms'):.1f} ({x('bf16','nms'):.2f}x) | {f('bf16a','nms'):.1f} ({x('bf16a','nms'):.2f}x) |")
PY
fi

if [[ -z ${SKIP_TRAIN:-} ]]; then
  DATA=$OUT/synth-ulm-240-512
  [[ -f $DATA/dataset.yaml ]] || "$BIN" synth --preset ulm --n 240 --seed 0 --imgsz 512 --out "$DATA" --quiet
  : > "$OUT/train.tsv"
  for r in $(seq "$ROUNDS"); do
    for cfg in "320 8" "512 16"; do
      set -- $cfg
      for prec in fp32 bf16 bf16-autocast; do
        mode=copy; [[ $prec == bf16-autocast ]] && mode=autocast
        name="train-$1-$2-$prec-$r"
        rm -rf "$OUT/runs/$name"
        "$BIN" train --config configs/experiments/quickstart.yaml name="$name" project="$OUT/runs" \
          data.dataset="$DATA/dataset.yaml" data.imgsz="$1" train.batch="$2" train.nbs="$2" train.epochs=2 \
          train.max_iters="$TRAIN_ITERS" train.plots=false data.max_images=$(( $2 * TRAIN_ITERS )) \
          train.precision="${prec%-autocast}" train.precision_mode="$mode" threads="$THREADS" log_level=warn > "$OUT/$name.log" 2>&1
        python3 -c "
import csv,sys; r=list(csv.DictReader(open('$OUT/runs/$name/results.csv')))[-1]
print('$1\t$2\t$prec\t' + r['images_per_s'] + '\t' + r['time/forward'] + '\t' + r['time/backward'] + '\t' + r['time/data'])" >> "$OUT/train.tsv"
      done
    done
  done
  python3 - "$OUT/train.tsv" <<'PY'
import sys, collections
d = collections.defaultdict(list)
for line in open(sys.argv[1]):
    s, b, p, ips, fw, bw, dw = line.split()
    d[(s, b, p)].append((float(ips), float(fw), float(bw), float(dw)))
print("\nTraining yolov7-tiny (quickstart recipe, loader included), second epoch, images/s (median of rounds):\n")
print("| imgsz | batch | fp32 img/s | bf16 copy img/s | bf16 autocast img/s | fp32 / copy / autocast fwd+bwd s |")
print("|---|---|---|---|---|---|")
med = lambda v: sorted(v)[len(v) // 2]
for (s, b) in sorted({(k[0], k[1]) for k in d}, key=lambda k: int(k[0])):
    f, g, a = d[(s, b, "fp32")], d[(s, b, "bf16")], d[(s, b, "bf16-autocast")]
    fi, gi, ai = (med([x[0] for x in v]) for v in (f, g, a))
    fb = lambda v: f"{med([x[1] for x in v]) + med([x[2] for x in v]):.1f}"
    print(f"| {s} | {b} | {fi:.2f} | {gi:.2f} ({gi / fi:.2f}x) | {ai:.2f} ({ai / fi:.2f}x) | {fb(f)} / {fb(g)} / {fb(a)} |")
PY
fi
