#!/usr/bin/env bash
# The generalization study (docs/reproducing.md "Generalization"): train Y7-D,
# Y7-D-Geo and Y7-D+C on one rig range (omnidist ablate), then score every
# model and Y7-Geo (on Y7-D's boxes) on the in-range test split and on two
# out-of-range sets (a higher mount, a second lens), and print one table.
#   scripts/generalization.sh [CONFIG] [key=value ...]   (overrides go to ablate)
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-build/omnidist}
CFG=${1:-configs/ablations/generalization-ulm-cpu.yaml}
shift || true
OUT=runs/ablation-$(basename "$CFG" .yaml)
IMGSZ=256
"$BIN" ablate --config "$CFG" "$@"
# Out-of-range sets: never trained on, so every split of them is a test set.
[ -f datasets/gen-ulm-h5-7/dataset.yaml ] ||
  "$BIN" synth --preset ulm --n 100 --seed 1 --imgsz $IMGSZ --height-range 5,7 --out datasets/gen-ulm-h5-7 --quiet
[ -f datasets/gen-ulm-stereo/dataset.yaml ] ||
  "$BIN" synth --preset ulm --n 100 --seed 2 --imgsz $IMGSZ --height-range 2,4 --lens stereographic \
    --out datasets/gen-ulm-stereo --quiet
score() {  # model-folder estimator dataset split tag
  local dir="$OUT/$1/gen_$5_$2"
  [ -f "$dir/metrics.json" ] ||
    "$BIN" eval --weights "$OUT/$1/best.ckpt" --data "$3" --split "$4" --distance "$2" --out "$dir" \
      data.imgsz=$IMGSZ > /dev/null
}
for m in y7-d y7-d-geo y7-dc; do
  score $m learned datasets/gen-ulm-h2-4/dataset.yaml test in
  score $m learned datasets/gen-ulm-h5-7/dataset.yaml train h5-7
  score $m learned datasets/gen-ulm-stereo/dataset.yaml train stereo
done
score y7-d geometric datasets/gen-ulm-h2-4/dataset.yaml test in
score y7-d geometric datasets/gen-ulm-h5-7/dataset.yaml train h5-7
score y7-d geometric datasets/gen-ulm-stereo/dataset.yaml train stereo
python3 - "$OUT" <<'PY'
import json, sys, os
out = sys.argv[1]
rows = [("Y7-D", "y7-d", "learned"), ("Y7-D-Geo", "y7-d-geo", "learned"),
        ("Y7-D+C", "y7-dc", "learned"), ("Y7-Geo", "y7-d", "geometric")]
sets = [("in", "in range (2-4 m, KB lens)"), ("h5-7", "higher mount (5-7 m)"), ("stereo", "stereographic lens (2-4 m)")]
print("| Model | " + " | ".join(f"{t} Abs.Err (m) | Rel.Err | mAP50" for _, t in sets) + " |")
print("|---|" + "---|---|---|" * len(sets))
for name, folder, est in rows:
    cells = []
    for tag, _ in sets:
        p = os.path.join(out, folder, f"gen_{tag}_{est}", "metrics.json")
        o = json.load(open(p))["overall"]
        f = lambda v, d: "-" if v is None else f"{v:.{d}f}"
        cells += [f(o.get("abs_err"), 2), f(o.get("w_err"), 3), f(o.get("map50"), 3)]
    print(f"| {name} | " + " | ".join(cells) + " |")
PY
