#!/usr/bin/env python3
"""Re-save an official YOLOv7 checkpoint as a plain dict of tensors.

Official checkpoints (yolov7.pt, yolov7-tiny.pt, ...) pickle whole Python
objects (models.yolo.Model), which only the official code can unpickle.
OmniDist (LibTorch's torch::pickle_load) reads a plain ``dict`` of tensors
with the official key names (model.0.conv.weight, model.105.m.0.weight, ...),
plus ``omnidist.head_layout``: an int64 tensor [nc, extras] saying how the
detection head's rows per anchor split (box 4, objectness 1, nc classes, then
extra outputs such as distance). The split cannot be read off the shapes (a
2-class head with distance has the rows of a 3-class official head), so
OmniDist refuses an unmarked dict whose head could be copied. PyTorch's
``load_state_dict(strict=True)`` wants the key popped first.

Usage (the official repository must be importable, e.g. on PYTHONPATH):

    PYTHONPATH=/path/to/yolov7 /usr/bin/python3 scripts/convert_yolov7_weights.py \
        yolov7-tiny.pt yolov7-tiny.dict.pt

then e.g. ``omnidist raw --model configs/models/yolov7-tiny.yaml --nc 80
--no-distance --weights yolov7-tiny.dict.pt --input x.pt --out y.pt``.
"""
import argparse
import sys

LAYOUT_KEY = "omnidist.head_layout"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("checkpoint", help="official .pt checkpoint (needs the official repo on PYTHONPATH)")
    ap.add_argument("out", help="output file: a plain dict {key: tensor} written with torch.save")
    ap.add_argument("--nc", type=int, default=None,
                    help="class count of the head; needed when CHECKPOINT is a plain state dict "
                         "(a model object says it)")
    ap.add_argument("--use-model", action="store_true",
                    help="take ckpt['model'] even when ckpt['ema'] is present (default: EMA when present)")
    args = ap.parse_args(argv)

    try:
        import torch
    except ImportError:
        sys.exit("error: PyTorch is not importable by this interpreter; use /usr/bin/python3 (python3-torch)")

    try:
        ckpt = torch.load(args.checkpoint, map_location="cpu")
    except (ModuleNotFoundError, AttributeError) as e:
        sys.exit(f"error: unpickling {args.checkpoint} needs the official YOLOv7 code ({e}); "
                 "put the WongKinYiu/yolov7 checkout on PYTHONPATH")
    except Exception as e:  # noqa: BLE001 - report any unpickling failure plainly
        sys.exit(f"error: cannot load {args.checkpoint}: {e}")

    model = ckpt
    if isinstance(ckpt, dict):
        if not args.use_model and ckpt.get("ema") is not None:
            model = ckpt["ema"]
        elif "model" in ckpt:
            model = ckpt["model"]
    nc = args.nc
    if hasattr(model, "state_dict"):
        state = model.float().state_dict()
        detect = model.model[-1] if hasattr(model, "model") else None
        if getattr(detect, "nc", None) is not None:
            if nc is not None and nc != detect.nc:
                sys.exit(f"error: --nc {nc}, but the model's head has {detect.nc} classes")
            nc = int(detect.nc)
    elif isinstance(model, dict) and all(isinstance(v, torch.Tensor) for v in model.values()):
        state = model  # already a state dict
    else:
        sys.exit(f"error: {args.checkpoint} holds neither a model nor a state dict")

    plain = {k: v.detach().cpu().contiguous() for k, v in state.items() if k != LAYOUT_KEY}
    heads = sorted({int(k.split(".")[1]) for k in plain if k.startswith("model.") and ".m.0.weight" in k})
    if nc is None:
        sys.exit(f"error: {args.checkpoint} is a plain state dict: say its head's class count with --nc N")
    if heads:
        d = heads[-1]
        anchors = plain.get(f"model.{d}.anchors")
        na = anchors.shape[1] if anchors is not None and anchors.dim() == 3 else 3
        rows = plain[f"model.{d}.m.0.weight"].shape[0] // na
        extras = rows - 5 - nc
        if extras < 0:
            sys.exit(f"error: the head has {rows} rows per anchor, fewer than 5 + {nc} classes")
    else:
        extras = 0
    plain[LAYOUT_KEY] = torch.tensor([nc, extras], dtype=torch.long)
    torch.save(plain, args.out)
    print(f"wrote {len(plain) - 1} tensors ({sum(v.numel() for v in plain.values() if v.is_floating_point()):,} "
          f"float values) to {args.out}; detection head at model.{heads[-1] if heads else '?'}: "
          f"{nc} classes, {extras} extra outputs per anchor")


if __name__ == "__main__":
    main()
