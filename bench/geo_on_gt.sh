#!/usr/bin/env bash
# The geometric baseline's error from the calibration alone: Y7-Geo's
# distances on the ground-truth boxes of a split (every object matched, score 1).
#   bench/geo_on_gt.sh DATASET_DIR [SPLIT=test] [IMGSZ=512] [OUT=runs/geo-on-gt] [BUILD=build]
# IMGSZ is the side of the dataset's square images (labels are normalised).
set -euo pipefail
ds=${1:?usage: bench/geo_on_gt.sh DATASET_DIR [SPLIT] [IMGSZ] [OUT] [BUILD]}
split=${2:-test}
sz=${3:-512}
out=${4:-runs/geo-on-gt}
build=${5:-build}
mkdir -p "$out"
pred="$out/gt_$split.jsonl"
: > "$pred"
for f in "$ds/labels/$split"/*.txt; do
  stem=$(basename "$f" .txt)
  awk -v s="$stem" -v z="$sz" 'NF >= 5 {
      printf "{\"image\": \"%s\", \"class\": %d, \"score\": 1, \"bbox\": [%.3f, %.3f, %.3f, %.3f]}\n",
             s, $1, ($2 - $4 / 2) * z, ($3 - $5 / 2) * z, ($2 + $4 / 2) * z, ($3 + $5 / 2) * z }' "$f" >> "$pred"
done
"$build/omnidist" eval --predictions "$pred" --data "$ds/dataset.yaml" --split "$split" \
    --distance geometric --out "$out"
