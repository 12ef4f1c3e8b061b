#!/usr/bin/env bash
# OmniDist's CPU inference against ONNX Runtime and OpenVINO running the same
# exported model (docs/performance.md "Against OpenVINO and ONNX Runtime"):
# yolov7-tiny with the distance output, batch 1, forward only (decode
# included, no NMS), median ms.
#   bench/peers.sh [threads=2] [sizes="640 1024"]
# Environment: ROUNDS (3) rounds per size, each an `omnidist bench` of every
# OmniDist path (interleaved) followed by bench/peers.py of every peer path
# (interleaved); ITERS (6) timed runs per path and round; the table gives
# the median over rounds of each round's median, and the least time seen
# (on a machine shared with other work the minimum is the steadier figure). PEERS_VENV (.venv-peers):
# the virtual environment the PyPI packages below are installed into on the
# first run; BENCH_DIR (${TMPDIR:-/tmp}/omnidist-peers).
#
# The model: a yolov7-tiny checkpoint trained for one epoch on a small
# synthetic set (its weights do not change the speed), calibrated for int8
# on that set (`omnidist quantize`), exported at each size as the fp32 ONNX
# and the int8 QDQ ONNX (`omnidist export --precision int8`). OmniDist's
# own paths (fp32, bf16 where the CPU has native bf16, int8; fused +
# channels-last) run the same architecture through `omnidist bench`.
set -euo pipefail
cd "$(dirname "$0")/.."
THREADS=${1:-2}; SIZES=${2:-640 1024}
ROUNDS=${ROUNDS:-3}; ITERS=${ITERS:-6}
BIN=build/omnidist
[[ -x $BIN ]] || bash scripts/setup.sh
OUT=${BENCH_DIR:-${TMPDIR:-/tmp}/omnidist-peers}
VENV=${PEERS_VENV:-.venv-peers}
PINS=(onnxruntime==1.32.0 openvino==2026.5.1 numpy==2.4.6)
mkdir -p "$OUT"
if ! "$VENV/bin/python" -c "import onnxruntime, openvino, numpy" 2>/dev/null; then
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install -q --disable-pip-version-check "${PINS[@]}"
fi
PY="$VENV/bin/python"

# The checkpoint, its int8 calibration and the ONNX files (made once per BENCH_DIR).
NC=2
CKPT=$OUT/runs/peers/last.ckpt
if [[ ! -f $CKPT ]]; then
  "$BIN" synth --preset ulm --n 48 --seed 0 --imgsz 320 --out "$OUT/data" --quiet
  "$BIN" train --config configs/experiments/quickstart.yaml name=peers project="$OUT/runs" \
    data.dataset="$OUT/data/dataset.yaml" train.epochs=1 threads="$THREADS" log_level=warn > "$OUT/train.log" 2>&1
  "$BIN" quantize --weights "$CKPT" quant.calib_images=16 log_level=warn
fi
for s in $SIZES; do
  [[ -f $OUT/model-$s.onnx ]] || "$BIN" export --weights "$CKPT" --format onnx --imgsz "$s" --out "$OUT/model-$s.onnx" --log-level warn
  [[ -f $OUT/model-$s-int8.onnx ]] || "$BIN" export --weights "$CKPT" --format onnx --precision int8 --imgsz "$s" \
    --out "$OUT/model-$s-int8.onnx" --log-level warn
done

PRECISIONS=fp32,int8
grep -qw avx512_bf16 /proc/cpuinfo && PRECISIONS=fp32,bf16,int8
LOG=$OUT/peers.log
CPU="$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs) (family $(grep -m1 'cpu family' /proc/cpuinfo | cut -d: -f2 | xargs), model $(grep -m1 '^model[[:space:]]*:' /proc/cpuinfo | cut -d: -f2 | xargs); $(grep -m1 -ow 'avx512_bf16\|avx512_vnni\|amx_bf16' /proc/cpuinfo | sort -u | xargs))"
echo "# $(date -u '+%F %H:%M UTC')  $CPU  threads $THREADS  rounds $ROUNDS  iters $ITERS  load $(cut -d' ' -f1-3 /proc/loadavg)" | tee "$LOG"
for s in $SIZES; do
  for r in $(seq "$ROUNDS"); do
    echo "## omnidist $s" >> "$LOG"
    "$BIN" bench --model configs/models/yolov7-tiny.yaml --nc "$NC" --imgsz "$s" --threads "$THREADS" --iters "$ITERS" \
      --warmup 2 --fuse --channels-last --precision "$PRECISIONS" >> "$LOG"
    "$PY" bench/peers.py --fp32 "$OUT/model-$s.onnx" --int8 "$OUT/model-$s-int8.onnx" --size "$s" --threads "$THREADS" \
      --iters "$ITERS" --warmup 2 >> "$LOG"
  done
done
grep -m1 "^# onnxruntime" "$LOG" || true
"$PY" - "$LOG" "$CPU" "$THREADS" <<'PY'
import re, statistics, sys
log, cpu, threads = sys.argv[1:4]
med, low, size, path = {}, {}, None, None  # (size, path) -> per-round medians, minima
names = {"": "OmniDist fp32", "bf16": "OmniDist bf16", "int8": "OmniDist int8"}
peer_names = {"ort-fp32": "ONNX Runtime fp32", "ort-int8": "ONNX Runtime, int8 QDQ ONNX",
              "ov-fp32": "OpenVINO fp32", "ov-bf16": "OpenVINO, bf16 hint, fp32 ONNX", "ov-int8": "OpenVINO, int8 QDQ ONNX"}
precision = {"OmniDist fp32": "fp32", "OmniDist bf16": "bf16", "OmniDist int8": "int8",
             "ONNX Runtime fp32": "fp32", "ONNX Runtime, int8 QDQ ONNX": "int8", "OpenVINO fp32": "fp32",
             "OpenVINO, bf16 hint, fp32 ONNX": "bf16", "OpenVINO, int8 QDQ ONNX": "int8"}
for line in open(log):
    if line.startswith("## omnidist"):
        size = int(line.split()[2])
    elif line.startswith("[fused"):
        v = line[1:line.index("]")].split("+")
        path = names[v[2] if len(v) > 2 else ""]
    elif line.lstrip().startswith("forward ") and path:
        m = re.search(r"median ([0-9.]+) ms \(min ([0-9.]+)", line)
        med.setdefault((size, path), []).append(float(m.group(1)))
        low.setdefault((size, path), []).append(float(m.group(2)))
        path = None
    elif line.startswith("peer "):
        f = line.split()
        med.setdefault((int(f[2]), peer_names[f[1]]), []).append(float(f[4]))
        low.setdefault((int(f[2]), peer_names[f[1]]), []).append(float(f[6]))
for s in sorted({k[0] for k in med}):
    rows = {p: (statistics.median(v), min(low[(z, p)])) for (z, p), v in med.items() if z == s}
    peers = {p: t for p, t in rows.items() if not p.startswith("OmniDist")}
    best = [min(t[i] for t in peers.values()) for i in (0, 1)]
    rounds = len(next(iter(med.values())))
    print(f"\n{s} px, {cpu}, {threads} threads, batch 1, forward only; median = median over {rounds} rounds of each "
          f"round's median, min = least time seen; ratio = peer ms / path ms (> 1: faster than the peer), "
          f"on the medians / on the minima:\n")
    print("| path | median ms | min ms | vs best peer | vs best peer in its precision |")
    print("|---|---:|---:|---:|---:|")
    for p, t in sorted(rows.items(), key=lambda kv: kv[1][0]):
        same = [pt for pp, pt in peers.items() if precision[pp] == precision[p]]
        ratio = lambda ref: f"{ref[0] / t[0]:.2f}× / {ref[1] / t[1]:.2f}×"
        cell = ratio([min(x[i] for x in same) for i in (0, 1)]) if same else "–"
        name = f"**{p}**" if p.startswith("OmniDist") else p
        print(f"| {name} | {t[0]:.1f} | {t[1]:.1f} | {ratio(best)} | {cell} |")
PY
