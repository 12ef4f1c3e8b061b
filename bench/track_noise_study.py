#!/usr/bin/env python3
"""Detections made from a synthetic sequence's ground truth with known errors,
for studying the tracker apart from any detector.

    track_noise_study.py SEQ_DIR OUT_DET_TXT [--seed 0] [--rel-noise 0.08] [--bias 0.03]

Each ground-truth box (gt/gt.txt of `omnidist synth --sequence`) becomes a
detection unless it is mostly hidden (visibility < 0.3) or missed (5 %); its
box is jittered (σ 4 % of its size), its score falls with its visibility (so
partly hidden objects reach the tracker's second stage), and its distance is
d·(1 + b) + N(0, rel_noise·d): b a per-object bias N(0, bias) (what a
detector's distance head gets wrong consistently) plus per-frame noise (what
a track can smooth). A few false positives are added. Rows are MOTChallenge
det.txt with the distance as column 11, for `omnidist track --detections`.
"""
import argparse
import random


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("seq")
    ap.add_argument("out")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--rel-noise", type=float, default=0.08)
    ap.add_argument("--bias", type=float, default=0.03)
    a = ap.parse_args()
    rng = random.Random(a.seed)
    bias = {}
    rows, frames, size = [], 0, 0
    for line in open(a.seq + "/gt/gt.txt"):
        f = line.strip().split(",")
        if len(f) < 10:
            continue
        frame, tid = int(f[0]), int(f[1])
        x, y, w, h = (float(v) for v in f[2:6])
        cls, vis, d = int(float(f[7])) - 1, float(f[8]), float(f[9])
        frames, size = max(frames, frame), max(size, x + w, y + h)
        if vis < 0.3 or rng.random() < 0.05:
            continue
        b = bias.setdefault(tid, rng.gauss(0, a.bias))
        j = lambda v, s: v + rng.gauss(0, 0.04 * s)
        score = min(0.95, max(0.15, 0.35 + 0.6 * vis + rng.gauss(0, 0.05)))
        dist = max(0.0, d * (1 + b) + rng.gauss(0, a.rel_noise * d))
        rows.append((frame, j(x, w), j(y, h), w * (1 + rng.gauss(0, 0.04)), h * (1 + rng.gauss(0, 0.04)), score, dist,
                     max(0, cls)))
    for _ in range(frames // 5):  # false positives: short-lived, low score
        frame = rng.randint(1, frames)
        rows.append((frame, rng.uniform(0, size - 20), rng.uniform(0, size - 20), 15, 15, rng.uniform(0.2, 0.6),
                     rng.uniform(1, 50), 0))
    rows.sort()
    with open(a.out, "w") as out:
        for frame, x, y, w, h, s, d, c in rows:
            out.write("%d,-1,%.2f,%.2f,%.2f,%.2f,%.3f,%d,-1,-1,%.3f\n" % (frame, x, y, w, h, s, c, d))


if __name__ == "__main__":
    main()
