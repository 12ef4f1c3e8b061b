#!/usr/bin/env bash
# int8 against fp32 on trained checkpoints (docs/performance.md "Accuracy of
# int8"): each checkpoint scored on its own test split in fp32 and in int8
# with each clip method (quant.method), calibrated on quant.calib_images of
# its training split; prints mAP@50 and Abs.Err overall and Abs.Err per
# distance bin, with the change from fp32.
#   bench/int8_accuracy.sh CKPT... [-- key=value overrides for the int8 runs]
# e.g. bench/int8_accuracy.sh runs/*/*/best.ckpt -- quant.fp32_stem=2
# Environment: METHODS ("max percentile mse"), DATA (a dataset.yaml to score
# every checkpoint on instead of its own, e.g. a larger test split from the
# same generator), BENCH_DIR (${TMPDIR:-/tmp}/omnidist-int8-eval), THREADS (2).
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=build/omnidist
[[ -x $BIN ]] || bash scripts/setup.sh
OUT=${BENCH_DIR:-${TMPDIR:-/tmp}/omnidist-int8-eval}
METHODS=${METHODS:-max percentile mse}
mkdir -p "$OUT"
ckpts=(); extra=()
while (($#)); do
  if [[ $1 == -- ]]; then shift; extra=("$@"); break; fi
  ckpts+=("$1"); shift
done
((${#ckpts[@]})) || { echo "usage: bench/int8_accuracy.sh CKPT... [-- overrides]" >&2; exit 2; }
for ck in "${ckpts[@]}"; do
  name=$(echo "$ck" | tr '/' '_')
  data=(); [[ -n ${DATA:-} ]] && data=(--data "$DATA")
  runs=("fp32:precision=fp32")
  for m in $METHODS; do runs+=("int8-$m:precision=int8 quant.method=$m"); done
  for r in "${runs[@]}"; do
    tag=${r%%:*}; ov=${r#*:}
    more=(); [[ $tag == int8-* ]] && more=("${extra[@]}")
    # shellcheck disable=SC2086
    "$BIN" eval --weights "$ck" "${data[@]}" --split test $ov threads="${THREADS:-2}" "${more[@]}" \
      --out "$OUT/$name-$tag" > "$OUT/$name-$tag.log" 2>&1 || { echo "$ck: eval failed ($tag): $OUT/$name-$tag.log" >&2; continue 2; }
  done
done
python3 - "$OUT" "$METHODS" "${ckpts[@]}" <<'PY'
import json, sys
out, methods, ckpts = sys.argv[1], sys.argv[2].split(), sys.argv[3:]
def load(ck, tag):
    try:
        return json.load(open(f"{out}/{ck.replace('/', '_')}-{tag}/metrics.json"))
    except OSError:
        return None
print("| checkpoint | GT | fp32 mAP@50 / Abs.Err | " + " | ".join(f"int8 {m}: Δ mAP@50 / Δ Abs.Err" for m in methods) + " |")
print("|---|---|---|" + "---|" * len(methods))
for ck in ckpts:
    a = load(ck, "fp32")
    if not a:
        continue
    o = a["overall"]
    if o["abs_err"] is None:
        print(f"| {ck} | {o['n_gt']} | no matched detection: skipped |" + " |" * len(methods))
        continue
    cells = []
    for m in methods:
        b = load(ck, f"int8-{m}")
        if not b:
            cells.append("–")
            continue
        p = b["overall"]
        if o["abs_err"] is None or p["abs_err"] is None:
            cells.append("no matches")
            continue
        cells.append(f"{p['map50'] - o['map50']:+.4f} / {100 * (p['abs_err'] / o['abs_err'] - 1):+.2f} %")
    print(f"| {ck} | {o['n_gt']} | {o['map50']:.4f} / {o['abs_err']:.3f} m | " + " | ".join(cells) + " |")
m = methods[-1]
print(f"\nAbs.Err per distance bin, fp32 → int8 ({m}):\n")
bins = None
rows = []
for ck in ckpts:
    a, b = load(ck, "fp32"), load(ck, f"int8-{m}")
    if not a or not b or a["overall"]["abs_err"] is None:
        continue
    bins = [x["bin"] for x in a["per_bin"]]
    cells = []
    for x, y in zip(a["per_bin"], b["per_bin"]):
        if x.get("abs_err") is None or y.get("abs_err") is None:
            cells.append("–")
        else:
            cells.append(f"{x['abs_err']:.3f} → {y['abs_err']:.3f} ({100 * (y['abs_err'] / x['abs_err'] - 1):+.1f} %)")
    rows.append(f"| {ck} | " + " | ".join(cells) + " |")
if bins:
    print("| checkpoint | " + " | ".join(f"{b} m" for b in bins) + " |")
    print("|---|" + "---|" * len(bins))
    print("\n".join(rows))
PY
