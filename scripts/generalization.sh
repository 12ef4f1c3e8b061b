#!/usr/bin/env bash
# The generalization study (docs/reproducing.md "Generalization"): train Y7-D,
# Y7-D-Geo, Y7-D+C and Y7-D-Geo+C on one rig range (omnidist ablate), then score every
# model and Y7-Geo (on Y7-D's boxes) on the in-range test split and on two
# out-of-range sets (a higher mount, a second lens), and print one table.
#   scripts/generalization.sh [CONFIG] [key=value ...]   (overrides go to ablate)
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-build/omnidist}
CFG=${1:-configs/ablations/generalization-ulm-cpu.yaml}
shift || true
OUT=runs/ablation-$(basename "$CFG" .yaml)
IMGSZ=${IMGSZ:-320}
IN=datasets/gen-ulm-h2-4-$IMGSZ H57=datasets/gen-ulm-h5-7-$IMGSZ STEREO=datasets/gen-ulm-stereo-$IMGSZ
"$BIN" ablate --config "$CFG" "$@"
# Out-of-range sets: never trained on, so every split of them is a test set.
[ -f $H57/dataset.yaml ] ||
  "$BIN" synth --preset ulm --n 100 --seed 1 --imgsz $IMGSZ --height-range 5,7 --out $H57 --quiet
[ -f $STEREO/dataset.yaml ] ||
  "$BIN" synth --preset ulm --n 100 --seed 2 --imgsz $IMGSZ --height-range 2,4 --lens stereographic \
    --out $STEREO --quiet
score() {  # model-folder estimator dataset split tag
  local dir="$OUT/$1/gen_$5_$2"
  [ -f "$dir/metrics.json" ] ||
    "$BIN" eval --weights "$OUT/$1/best.ckpt" --data "$3" --split "$4" --distance "$2" --out "$dir" \
      data.imgsz=$IMGSZ > /dev/null
}
for m in y7-d y7-d-geo y7-dc y7-d-geo-c y7-d-geo-polar; do
  score $m learned $IN/dataset.yaml test in
  score $m learned $H57/dataset.yaml train h5-7
  score $m learned $STEREO/dataset.yaml train stereo
done
score y7-d geometric $IN/dataset.yaml test in
score y7-d geometric $H57/dataset.yaml train h5-7
score y7-d geometric $STEREO/dataset.yaml train stereo
python3 - "$OUT" <<'PY'
import json, sys, os
out = sys.argv[1]
rows = [("Y7-D", "y7-d", "learned"), ("Y7-D-Geo", "y7-d-geo", "learned"),
        ("Y7-D+C", "y7-dc", "learned"), ("Y7-D-Geo+C", "y7-d-geo-c", "learned"),
        ("Y7-D-Geo-polar", "y7-d-geo-polar", "learned"), ("Y7-Geo", "y7-d", "geometric")]
sets = [("in", "in range (2-4 m, KB lens)"), ("h5-7", "higher mount (5-7 m)"), ("stereo", "stereographic lens (2-4 m)")]
print("Cells: Abs.Err (m) / W.Err / mAP@50 / matched of ground-truth objects\n")
print("| Model | " + " | ".join(t for _, t in sets) + " |")
print("|---|" + "---|" * len(sets))
for name, folder, est in rows:
    cells = []
    for tag, _ in sets:
        p = os.path.join(out, folder, f"gen_{tag}_{est}", "metrics.json")
        o = json.load(open(p))["overall"]
        f = lambda v, d: "-" if v is None else f"{v:.{d}f}"
        cells.append(f"{f(o.get('abs_err'), 2)} / {f(o.get('w_err'), 3)} / {f(o.get('map50'), 3)} / "
                     f"{o.get('n_matched', 0)} of {o.get('n_gt', 0)}")
    print(f"| {name} | " + " | ".join(cells) + " |")
PY
