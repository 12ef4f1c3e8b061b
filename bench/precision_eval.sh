#!/usr/bin/env bash
# Scores fp32-trained checkpoints in fp32 and in bf16 (the inference model
# cast: fused, channels-last, fp32 stem and output layers) on their own test
# split and prints the change in mAP@50 and Abs.Err (the first bf16
# accuracy criterion; docs/performance.md "Accuracy of bf16").
#   bench/precision_eval.sh CKPT... [-- key=value overrides for the bf16 run]
# e.g. bench/precision_eval.sh runs/*/*/best.ckpt -- precision_fp32_stem=0
# Environment: BENCH_DIR (${TMPDIR:-/tmp}/omnidist-precision-eval), THREADS (2).
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=build/omnidist
[[ -x $BIN ]] || bash scripts/setup.sh
OUT=${BENCH_DIR:-${TMPDIR:-/tmp}/omnidist-precision-eval}
mkdir -p "$OUT"
ckpts=(); extra=()
while (($#)); do
  if [[ $1 == -- ]]; then shift; extra=("$@"); break; fi
  ckpts+=("$1"); shift
done
((${#ckpts[@]})) || { echo "usage: bench/precision_eval.sh CKPT... [-- overrides]" >&2; exit 2; }
echo "| checkpoint | GT | mAP@50 fp32 → bf16 | Abs.Err (m) fp32 → bf16 | matched |"
echo "|---|---|---|---|---|"
for ck in "${ckpts[@]}"; do
  name=$(echo "$ck" | tr '/' '_')
  for p in fp32 bf16; do
    more=(); [[ $p == bf16 ]] && more=("${extra[@]}")
    "$BIN" eval --weights "$ck" --split test --precision "$p" threads="${THREADS:-2}" "${more[@]}" \
      --out "$OUT/$name-$p" > "$OUT/$name-$p.log" 2>&1 || { echo "| $ck | eval failed ($p): $OUT/$name-$p.log |"; continue 2; }
  done
  python3 - "$OUT/$name" "$ck" <<'PY'
import json, sys
a, b = [json.load(open(f"{sys.argv[1]}-{p}/metrics.json"))["overall"] for p in ("fp32", "bf16")]
print(f"| {sys.argv[2]} | {a['n_gt']} | {a['map50']:.4f} → {b['map50']:.4f} ({b['map50'] - a['map50']:+.4f}) "
      f"| {a['abs_err']:.4f} → {b['abs_err']:.4f} ({100 * (b['abs_err'] / a['abs_err'] - 1):+.2f} %) "
      f"| {a['n_matched']} / {b['n_matched']} |")
PY
done
