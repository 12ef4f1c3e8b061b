#!/usr/bin/env python3
"""Seed corpora for bench/fuzz.sh from a synthetic dataset (omnidist synth).

fuzz_seeds.py SYNTH_DIR OUT CONFIGS_DIR  ->  OUT/<target>/seed_N
Each target's input layout is described in fuzz/<target>.cpp.
"""
import glob, json, os, sys

synth, out, configs = sys.argv[1:4]


def put(target, name, data):
    d = os.path.join(out, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


labels = sorted(glob.glob(os.path.join(synth, "labels", "*", "*.txt")))
rows = []  # (stem, line fields)
for i, p in enumerate(labels):
    stem = os.path.splitext(os.path.basename(p))[0]
    text = open(p).read()
    poly_p = p.replace(os.sep + "labels" + os.sep, os.sep + "polygons" + os.sep)
    poly = open(poly_p).read() if os.path.exists(poly_p) else ""
    # first byte: image size / class count selector (see fuzz_labels.cpp)
    put("fuzz_labels", "seed_%d" % i, bytes([0x31 + i]) + text.encode() + b"\0" + poly.encode())
    for line in text.splitlines():
        if line.strip():
            rows.append((stem, [float(v) for v in line.split()]))

put("fuzz_dataset_yaml", "dataset", b"\0" + open(os.path.join(synth, "dataset.yaml"), "rb").read())
put("fuzz_dataset_yaml", "calibration", b"\1" + open(os.path.join(synth, "calibration.yaml"), "rb").read())

for i, p in enumerate(sorted(glob.glob(os.path.join(configs, "**", "*.yaml"), recursive=True))):
    if os.path.basename(p) == "default.yaml" or "/models/" in p:
        continue
    text = open(p, "rb").read()
    if b"base:" in text:  # bases resolve next to the file: not in a corpus
        continue
    put("fuzz_config", "cfg_%d" % i, text + b"\0train.epochs=3\nmodel.imgsz=64\n")
put("fuzz_config", "overrides", b"train: {epochs: 2}\n\0train.lr0=0.01\ndata.path=x\n")

W = H = 64
lines, images, anns = [], [], []
stems = sorted({s for s, _ in rows})
for k, s in enumerate(stems):
    images.append({"id": k + 1, "file_name": s + ".png", "width": W, "height": H,
                   "camera_height": 5.0, "condition": "day"})
for n, (s, v) in enumerate(rows):
    c, cx, cy, w, h = int(v[0]), v[1] * W, v[2] * H, v[3] * W, v[4] * H
    d = v[5] if len(v) > 5 else -1
    x1, y1 = cx - w / 2, cy - h / 2
    lines.append(json.dumps({"image": s, "class": c, "score": 0.5 + 0.01 * n,
                             "bbox": [x1, y1, x1 + w, y1 + h], "distance": d if d >= 0 else None}))
    anns.append({"id": n + 1, "image_id": stems.index(s) + 1, "category_id": 1, "bbox": [x1, y1, w, h],
                 "rotated_box": [cx, cy, w, h, 10.0 * n], "distance": d, "iscrowd": 0,
                 "segmentation": [[x1, y1, x1 + w, y1, x1 + w, y1 + h]]})
put("fuzz_predictions", "preds", b"\x02" + "\n".join(lines).encode() + b"\n")
put("fuzz_predictions", "preds_any", b"\x81" + "\n".join(lines).encode() + b"\n")
coco = {"images": images, "annotations": anns, "categories": [{"id": 1, "name": "person"}]}
put("fuzz_coco", "coco_rot", b"\x03" + json.dumps(coco).encode())
put("fuzz_coco", "coco_bbox", b"\x00" + json.dumps(coco).encode())

# fuzz_checkpoint's seed is written by the target itself (bench/fuzz.sh).
