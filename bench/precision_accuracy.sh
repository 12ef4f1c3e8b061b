#!/usr/bin/env bash
# Accuracy of bf16 against fp32 on the quickstart (docs/performance.md):
#  1. yolov7-tiny trained with the quickstart recipe, train.precision fp32 and
#     bf16 (train.precision_mode $MODE: copy = a bf16 working copy of the fp32
#     masters, the CPU default; or autocast), two seeds each (the seed-to-seed
#     spread is the yardstick);
#  2. every best.ckpt scored on the test split in fp32, and the fp32-trained
#     ones also in bf16 (the fp32 checkpoint evaluated in bf16).
#   bench/precision_accuracy.sh [epochs=12] [threads=2] [seeds="0 1"]
# The dataset is the quickstart's (synthetic ULM, 300 images at 320 px).
# Environment: MODE (copy), BENCH_DIR (${TMPDIR:-/tmp}/omnidist-precision). A finished
# run (its best.ckpt) is reused, not retrained.
set -euo pipefail
cd "$(dirname "$0")/.."
EPOCHS=${1:-12}; THREADS=${2:-2}; SEEDS=${3:-0 1}; MODE=${MODE:-copy}
BIN=build/omnidist
OUT=${BENCH_DIR:-${TMPDIR:-/tmp}/omnidist-precision}
DATA=$OUT/quickstart-ulm
[[ -f $DATA/dataset.yaml ]] || "$BIN" synth --preset ulm --n 300 --seed 0 --imgsz 320 --perturb 1 --out "$DATA" --quiet
: > "$OUT/accuracy.tsv"
# Seed by seed (fp32 then bf16 for each): a run cut short still has pairs.
for seed in $SEEDS; do
  for prec in fp32 bf16; do
    tag=$prec; [[ $prec == fp32 ]] || tag="$prec-$MODE"
    name="acc-$tag-s$seed-e$EPOCHS"
    [[ -f $OUT/runs/$name/best.ckpt ]] || "$BIN" train --config configs/experiments/quickstart.yaml name="$name" \
      project="$OUT/runs" data.dataset="$DATA/dataset.yaml" train.epochs="$EPOCHS" seed="$seed" \
      train.precision="$prec" train.precision_mode="$MODE" train.plots=false threads="$THREADS" log_level=warn > "$OUT/$name.log" 2>&1
    evals="fp32"; [[ $prec == fp32 ]] && evals="fp32 bf16"
    for ep in $evals; do
      line=$("$BIN" eval --weights "$OUT/runs/$name/best.ckpt" --data "$DATA/dataset.yaml" --split test \
        --out "$OUT/runs/$name/eval_test_$ep" --precision "$ep" threads="$THREADS" log_level=warn 2>/dev/null | awk '$1 == "all"' | head -1)
      echo -e "$prec\t$seed\t$ep\t$line" >> "$OUT/accuracy.tsv"
    done
  done
done
python3 - "$OUT/accuracy.tsv" "$EPOCHS" <<'PY'
import sys
rows = [l.rstrip("\n").split("\t") for l in open(sys.argv[1]) if l.strip()]
print(f"\nQuickstart ({sys.argv[2]} epochs), test split: trained in / evaluated in, mAP@50 and Abs.Err (m):\n")
print("| trained | seed | evaluated | mAP@50 | mAP@50:95 | Abs.Err | matched |")
print("|---|---|---|---|---|---|---|")
res = {}
for tp, seed, ep, line in rows:
    f = line.split()  # all P R mAP50 mAP50:95 AbsErr WErr CWAbs matched
    m50, m5095, ae, n = float(f[3]), float(f[4]), float(f[5]), f[8]
    res[(tp, seed, ep)] = (m50, ae)
    print(f"| {tp} | {seed} | {ep} | {m50:.4f} | {m5095:.4f} | {ae:.3f} | {n} |")
print()
for (tp, seed, ep), (m50, ae) in res.items():
    if tp == "fp32" and ep == "bf16":
        b50, bae = res[(tp, seed, "fp32")]
        print(f"fp32 checkpoint seed {seed} in bf16: d mAP@50 {m50 - b50:+.4f}, d Abs.Err {100 * (ae - bae) / bae:+.2f} %")
# Trained in bf16 against the seed-to-seed spread of fp32 (both scored in fp32):
# within when |mean bf16 − mean fp32| ≤ max − min over the fp32 seeds.
for k, name in ((0, "mAP@50"), (1, "Abs.Err")):
    f = [v[k] for (tp, s, ep), v in res.items() if tp == "fp32" and ep == "fp32"]
    b = [v[k] for (tp, s, ep), v in res.items() if tp == "bf16" and ep == "fp32"]
    if len(f) < 2 or not b:
        print(f"{name}: fp32 seeds {f}, bf16 seeds {b}: too few runs for a spread")
        continue
    spread, d = max(f) - min(f), sum(b) / len(b) - sum(f) / len(f)
    print(f"{name}: fp32 seeds {' '.join(f'{x:.4f}' for x in f)} (spread {spread:.4f}), bf16 seeds "
          f"{' '.join(f'{x:.4f}' for x in b)}: mean difference {d:+.4f} -> {'within' if abs(d) <= spread else 'OUTSIDE'} the fp32 spread")
PY
