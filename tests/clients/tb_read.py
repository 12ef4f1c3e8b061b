"""Read a TensorBoard event file with TensorBoard's own reader (the suite's
check of what the trainer writes, tests/engine/test_run_outputs.cpp).

    tb_read.py EVENTS_FILE   ->  JSON on stdout:
    {"scalars": {tag: [[step, value], ...]}, "images": {tag: [[step, width, height], ...]}}

A NaN or infinite value is written as null (JSON has no NaN).
"""
import json
import math
import sys

from tensorboard.backend.event_processing import event_accumulator as ea


def finite(v):
    return v if math.isfinite(v) else None


def main(path):
    acc = ea.EventAccumulator(path, size_guidance={ea.SCALARS: 0, ea.IMAGES: 0})
    acc.Reload()
    tags = acc.Tags()
    out = {
        "scalars": {t: [[e.step, finite(e.value)] for e in acc.Scalars(t)] for t in tags.get("scalars", [])},
        "images": {t: [[e.step, e.width, e.height] for e in acc.Images(t)] for t in tags.get("images", [])},
    }
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main(sys.argv[1])
