#!/usr/bin/env python3
"""Depth-Anything-V2 forward in plain PyTorch, a cross-check for the native model.

Written from the published architecture (DINOv2 ViT + DPT head, the official
parameter names), independently of the C++ code: it makes random weights,
saves them the way the official checkpoints are saved (torch.save of an
OrderedDict state dict with its _metadata), and writes the outputs for given
inputs. tests/model/test_depth_anything.cpp loads both and compares.

    depth_anything_reference.py OUT_DIR --dim 32 --depth 4 --heads 2 \
        --taps 0,1,2,3 --features 16 --out-channels 8,16,32,32 --max-depths 0,20 \
        --sizes 518x518,280x420

writes OUT_DIR/max_depth_<M>/{weights.pth, x_<HxW>.pt, y_<HxW>.pt} per max depth
(0: the relative model; M > 0: the metric model, sigmoid · M).
"""
import argparse
import collections
import math
import os

import torch
import torch.nn.functional as F


def make_weights(a, gen):
    d, hidden, f, oc = a.dim, a.dim * 4, a.features, a.out_channels
    w = collections.OrderedDict()

    def rnd(name, *shape, scale=0.1):
        w[name] = torch.randn(*shape, generator=gen) * scale

    rnd("pretrained.cls_token", 1, 1, d)
    rnd("pretrained.pos_embed", 1, 37 * 37 + 1, d)
    rnd("pretrained.mask_token", 1, d)
    rnd("pretrained.patch_embed.proj.weight", d, 3, 14, 14, scale=0.02)
    rnd("pretrained.patch_embed.proj.bias", d)
    for i in range(a.depth):
        p = "pretrained.blocks.%d." % i
        for n in ("norm1", "norm2"):
            w[p + n + ".weight"] = 1 + torch.randn(d, generator=gen) * 0.1
            rnd(p + n + ".bias", d)
        rnd(p + "attn.qkv.weight", 3 * d, d, scale=1 / math.sqrt(d))
        rnd(p + "attn.qkv.bias", 3 * d)
        rnd(p + "attn.proj.weight", d, d, scale=1 / math.sqrt(d))
        rnd(p + "attn.proj.bias", d)
        rnd(p + "ls1.gamma", d, scale=0.5)
        rnd(p + "mlp.fc1.weight", hidden, d, scale=1 / math.sqrt(d))
        rnd(p + "mlp.fc1.bias", hidden)
        rnd(p + "mlp.fc2.weight", d, hidden, scale=1 / math.sqrt(hidden))
        rnd(p + "mlp.fc2.bias", d)
        rnd(p + "ls2.gamma", d, scale=0.5)
    w["pretrained.norm.weight"] = 1 + torch.randn(d, generator=gen) * 0.1
    rnd("pretrained.norm.bias", d)
    h = "depth_head."
    for i in range(4):
        rnd(h + "projects.%d.weight" % i, oc[i], d, 1, 1, scale=1 / math.sqrt(d))
        rnd(h + "projects.%d.bias" % i, oc[i])
    rnd(h + "resize_layers.0.weight", oc[0], oc[0], 4, 4, scale=1 / math.sqrt(oc[0]))
    rnd(h + "resize_layers.0.bias", oc[0])
    rnd(h + "resize_layers.1.weight", oc[1], oc[1], 2, 2, scale=1 / math.sqrt(oc[1]))
    rnd(h + "resize_layers.1.bias", oc[1])
    rnd(h + "resize_layers.3.weight", oc[3], oc[3], 3, 3, scale=1 / math.sqrt(9 * oc[3]))
    rnd(h + "resize_layers.3.bias", oc[3])
    s = h + "scratch."
    for i in range(4):
        rnd(s + "layer%d_rn.weight" % (i + 1), f, oc[i], 3, 3, scale=1 / math.sqrt(9 * oc[i]))
    for i in range(1, 5):
        r = s + "refinenet%d." % i
        rnd(r + "out_conv.weight", f, f, 1, 1, scale=1 / math.sqrt(f))
        rnd(r + "out_conv.bias", f)
        for u in ("resConfUnit1", "resConfUnit2"):
            for c in ("conv1", "conv2"):
                rnd(r + u + "." + c + ".weight", f, f, 3, 3, scale=1 / math.sqrt(9 * f))
                rnd(r + u + "." + c + ".bias", f)
    rnd(s + "output_conv1.weight", f // 2, f, 3, 3, scale=1 / math.sqrt(9 * f))
    rnd(s + "output_conv1.bias", f // 2)
    rnd(s + "output_conv2.0.weight", 32, f // 2, 3, 3, scale=1 / math.sqrt(9 * f / 2))
    rnd(s + "output_conv2.0.bias", 32)
    rnd(s + "output_conv2.2.weight", 1, 32, 1, 1, scale=1 / math.sqrt(32))
    w[s + "output_conv2.2.bias"] = torch.tensor([0.05])
    # What nn.Module.state_dict() attaches; torch.save pickles it with BUILD.
    w._metadata = collections.OrderedDict([("", {"version": 1}), ("pretrained", {"version": 1})])
    return w


def pos_embedding(w, rows, cols):
    pe = w["pretrained.pos_embed"]
    n0 = pe.shape[1] - 1
    if rows * cols == n0 and rows == cols:
        return pe
    g0 = math.sqrt(n0)
    d = pe.shape[2]
    patch = pe[:, 1:].reshape(1, int(g0), int(g0), d).permute(0, 3, 1, 2)
    patch = F.interpolate(patch, scale_factor=((rows + 0.1) / g0, (cols + 0.1) / g0), mode="bicubic",
                          align_corners=False)
    assert patch.shape[-2:] == (rows, cols)
    return torch.cat([pe[:, :1], patch.permute(0, 2, 3, 1).reshape(1, rows * cols, d)], 1)


def encoder(w, a, x):
    rows, cols = x.shape[2] // 14, x.shape[3] // 14
    t = F.conv2d(x, w["pretrained.patch_embed.proj.weight"], w["pretrained.patch_embed.proj.bias"], stride=14)
    t = t.flatten(2).transpose(1, 2)
    t = torch.cat([w["pretrained.cls_token"].expand(t.shape[0], -1, -1), t], 1)
    t = t + pos_embedding(w, rows, cols)
    d, heads = a.dim, a.heads
    taps = []
    for i in range(a.depth):
        p = "pretrained.blocks.%d." % i
        y = F.layer_norm(t, (d,), w[p + "norm1.weight"], w[p + "norm1.bias"], 1e-6)
        b, n, _ = y.shape
        qkv = F.linear(y, w[p + "attn.qkv.weight"], w[p + "attn.qkv.bias"]).reshape(b, n, 3, heads, d // heads)
        q, k, v = qkv.permute(2, 0, 3, 1, 4)
        att = ((q * (d // heads) ** -0.5) @ k.transpose(-2, -1)).softmax(-1)
        y = F.linear((att @ v).transpose(1, 2).reshape(b, n, d), w[p + "attn.proj.weight"], w[p + "attn.proj.bias"])
        t = t + y * w[p + "ls1.gamma"]
        y = F.layer_norm(t, (d,), w[p + "norm2.weight"], w[p + "norm2.bias"], 1e-6)
        y = F.linear(F.gelu(F.linear(y, w[p + "mlp.fc1.weight"], w[p + "mlp.fc1.bias"])), w[p + "mlp.fc2.weight"],
                     w[p + "mlp.fc2.bias"])
        t = t + y * w[p + "ls2.gamma"]
        if i in a.taps:
            taps.append(F.layer_norm(t, (d,), w["pretrained.norm.weight"], w["pretrained.norm.bias"], 1e-6)[:, 1:])
    return taps, rows, cols


def conv(w, name, x, padding=0, stride=1):
    return F.conv2d(x, w[name + ".weight"], w.get(name + ".bias"), stride=stride, padding=padding)


def rcu(w, name, x):
    y = conv(w, name + ".conv1", F.relu(x), padding=1)
    return conv(w, name + ".conv2", F.relu(y), padding=1) + x


def fusion(w, name, x, skip=None, size=None):
    if skip is not None:
        x = x + rcu(w, name + ".resConfUnit1", skip)
    x = rcu(w, name + ".resConfUnit2", x)
    if size is None:
        x = F.interpolate(x, scale_factor=2, mode="bilinear", align_corners=True)
    else:
        x = F.interpolate(x, size=size, mode="bilinear", align_corners=True)
    return conv(w, name + ".out_conv", x)


def head(w, taps, rows, cols, metric):
    h = "depth_head."
    layers = []
    for i, t in enumerate(taps):
        x = t.permute(0, 2, 1).reshape(t.shape[0], t.shape[-1], rows, cols)
        x = conv(w, h + "projects.%d" % i, x)
        if i == 0:
            x = F.conv_transpose2d(x, w[h + "resize_layers.0.weight"], w[h + "resize_layers.0.bias"], stride=4)
        elif i == 1:
            x = F.conv_transpose2d(x, w[h + "resize_layers.1.weight"], w[h + "resize_layers.1.bias"], stride=2)
        elif i == 3:
            x = conv(w, h + "resize_layers.3", x, padding=1, stride=2)
        layers.append(conv(w, h + "scratch.layer%d_rn" % (i + 1), x, padding=1))
    s = h + "scratch."
    p = fusion(w, s + "refinenet4", layers[3], size=layers[2].shape[2:])
    p = fusion(w, s + "refinenet3", p, layers[2], size=layers[1].shape[2:])
    p = fusion(w, s + "refinenet2", p, layers[1], size=layers[0].shape[2:])
    p = fusion(w, s + "refinenet1", p, layers[0])
    out = conv(w, s + "output_conv1", p, padding=1)
    out = F.interpolate(out, (rows * 14, cols * 14), mode="bilinear", align_corners=True)
    out = F.relu(conv(w, s + "output_conv2.0", out, padding=1))
    out = conv(w, s + "output_conv2.2", out)
    return torch.sigmoid(out) if metric else F.relu(out)


def forward(w, a, x):
    taps, rows, cols = encoder(w, a, x)
    d = head(w, taps, rows, cols, a.metric > 0)
    d = d * a.metric if a.metric > 0 else F.relu(d)
    return d.squeeze(1)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--dim", type=int, default=32)
    ap.add_argument("--depth", type=int, default=4)
    ap.add_argument("--heads", type=int, default=2)
    ap.add_argument("--taps", default="0,1,2,3")
    ap.add_argument("--features", type=int, default=16)
    ap.add_argument("--out-channels", default="8,16,32,32")
    ap.add_argument("--max-depths", default="0", help="max_depth of each model to write (0: relative)")
    ap.add_argument("--sizes", default="518x518,280x420", help="HxW inputs")
    a = ap.parse_args()
    a.taps = [int(v) for v in a.taps.split(",")]
    a.out_channels = [int(v) for v in a.out_channels.split(",")]
    torch.set_num_threads(2)
    for m in a.max_depths.split(","):
        a.metric = float(m)
        write_case(a, os.path.join(a.out, "max_depth_%g" % a.metric))


def write_case(a, out):
    gen = torch.Generator().manual_seed(7)
    w = make_weights(a, gen)
    os.makedirs(out, exist_ok=True)
    torch.save(w, os.path.join(out, "weights.pth"))
    with torch.no_grad():
        for size in filter(None, a.sizes.split(",")):
            hh, ww = (int(v) for v in size.split("x"))
            x = torch.randn(1, 3, hh, ww, generator=gen)
            torch.save(x, os.path.join(out, "x_%s.pt" % size))
            torch.save(forward(w, a, x), os.path.join(out, "y_%s.pt" % size))

if __name__ == "__main__":
    main()
