#!/usr/bin/env python3
"""The Python reference for `omnidist bench`: the same YOLOv7 model YAML built
as the official PyTorch code builds it (models/common.py Conv/MP/SP/Concat/
IDetect, models/yolo.py parse_model and the IDetect inference decode), timed
the same way (median of N forward passes, batch 1, inference mode, fp32 CPU).

  /usr/bin/python3 bench/python_reference.py --model configs/models/yolov7-tiny.yaml \
      --imgsz 640 --threads 2 --iters 10 [--fuse] [--channels-last] [--nc 80]

Prints `params N` (must equal `omnidist info`'s count, which checks that both
sides time the same network) and `forward median_ms MS fps F`.
bench/python_vs_cpp.sh runs both sides interleaved and prints the ratio.
"""
import argparse
import math
import statistics
import time

import torch
import torch.nn as nn
import yaml


def autopad(k, p=None):
    return k // 2 if p is None else p


class Conv(nn.Module):
    def __init__(self, c1, c2, k=1, s=1, p=None, g=1, act=True):
        super().__init__()
        self.conv = nn.Conv2d(c1, c2, k, s, autopad(k, p), groups=g, bias=False)
        self.bn = nn.BatchNorm2d(c2)
        self.act = act if isinstance(act, nn.Module) else (nn.SiLU() if act is True else nn.Identity())

    def forward(self, x):
        return self.act(self.bn(self.conv(x)))

    def fuse(self):  # Conv + BN -> Conv with bias (the official fuse_conv_and_bn)
        c, b = self.conv, self.bn
        f = nn.Conv2d(c.in_channels, c.out_channels, c.kernel_size, c.stride, c.padding, groups=c.groups, bias=True)
        w = b.weight / torch.sqrt(b.running_var + b.eps)
        f.weight.data = c.weight.data * w.reshape(-1, 1, 1, 1)
        f.bias.data = b.bias.data - b.running_mean * w
        self.conv, self.bn = f, nn.Identity()


class MP(nn.Module):
    def __init__(self, k=2):
        super().__init__()
        self.m = nn.MaxPool2d(k, k)

    def forward(self, x):
        return self.m(x)


class SP(nn.Module):
    def __init__(self, k=3, s=1):
        super().__init__()
        self.m = nn.MaxPool2d(k, s, k // 2)

    def forward(self, x):
        return self.m(x)


class Concat(nn.Module):
    def __init__(self, d=1):
        super().__init__()
        self.d = d

    def forward(self, x):
        return torch.cat(x, self.d)


class ImplicitA(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.implicit = nn.Parameter(torch.zeros(1, c, 1, 1))

    def forward(self, x):
        return self.implicit + x


class ImplicitM(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.implicit = nn.Parameter(torch.ones(1, c, 1, 1))

    def forward(self, x):
        return self.implicit * x


class IDetect(nn.Module):
    def __init__(self, nc, anchors, ch, extra=0):
        super().__init__()
        self.no = nc + 5 + extra
        self.nl = len(anchors)
        self.na = len(anchors[0]) // 2
        a = torch.tensor(anchors, dtype=torch.float32).view(self.nl, -1, 2)
        self.register_buffer("anchor_grid", a.clone().view(self.nl, 1, -1, 1, 1, 2))
        self.m = nn.ModuleList(nn.Conv2d(c, self.no * self.na, 1) for c in ch)
        self.ia = nn.ModuleList(ImplicitA(c) for c in ch)
        self.im = nn.ModuleList(ImplicitM(self.no * self.na) for _ in ch)
        self.stride = None
        self.fused = False

    def fuse(self):  # the official IDetect.fuse: fold ImplicitA into the bias, ImplicitM into weight and bias
        for i in range(self.nl):
            c = self.m[i]
            c1, c2 = c.weight.shape[1], c.weight.shape[0]
            ia = self.ia[i].implicit.reshape(c1)
            c.bias.data += (c.weight.reshape(c2, c1) @ ia).reshape(c2)
            im = self.im[i].implicit.reshape(c2)
            c.bias.data *= im
            c.weight.data *= im.reshape(-1, 1, 1, 1)
        self.fused = True

    def forward(self, x):
        z = []
        for i in range(self.nl):
            if self.fused:
                x[i] = self.m[i](x[i])
            else:
                x[i] = self.im[i](self.m[i](self.ia[i](x[i])))
            bs, _, ny, nx = x[i].shape
            x[i] = x[i].view(bs, self.na, self.no, ny, nx).permute(0, 1, 3, 4, 2).contiguous()
            if not self.training:
                yv, xv = torch.meshgrid(torch.arange(ny), torch.arange(nx), indexing="ij")
                grid = torch.stack((xv, yv), 2).view(1, 1, ny, nx, 2).float()
                y = x[i].sigmoid()
                xy = (y[..., 0:2] * 2.0 - 0.5 + grid) * self.stride[i]
                wh = (y[..., 2:4] * 2) ** 2 * self.anchor_grid[i]
                y = torch.cat((xy, wh, y[..., 4:]), -1)
                z.append(y.view(bs, -1, self.no))
        return x if self.training else torch.cat(z, 1)


def evaluate(a, nc, anchors):
    """A YAML argument as parse_model reads it: Python where it evaluates, else the string ('nearest')."""
    if not isinstance(a, str):
        return a
    try:
        return eval(a, {"nn": nn, "nc": nc, "anchors": anchors, "None": None})
    except NameError:
        return a


class Model(nn.Module):
    def __init__(self, cfg, nc=None, extra=0):
        super().__init__()
        d = yaml.safe_load(open(cfg))
        nc = nc or d["nc"]
        anchors = d["anchors"]
        gd, gw = d.get("depth_multiple", 1.0), d.get("width_multiple", 1.0)
        layers, save, ch = [], [], [3]
        for i, (f, n, m, args) in enumerate(d["backbone"] + d["head"]):
            args = [evaluate(a, nc, anchors) for a in args]
            n = max(round(n * gd), 1) if n > 1 else n
            if m == "Conv":
                c1, c2 = ch[f], args[0]
                c2 = math.ceil(c2 * gw / 8) * 8 if c2 != nc else c2
                mod = Conv(c1, c2, *args[1:])
            elif m == "Concat":
                c2 = sum(ch[x] for x in f)
                mod = Concat(*args)
            elif m == "IDetect":
                mod = IDetect(nc, anchors, [ch[x] for x in f], extra)
                c2 = ch[f[-1]]
            elif m == "MP":
                mod, c2 = MP(*args), ch[f]
            elif m == "SP":
                mod, c2 = SP(*args), ch[f]
            elif m == "nn.Upsample":
                mod, c2 = nn.Upsample(*args), ch[f]
            else:
                raise SystemExit(f"{cfg}: layer {i}: module {m} is not in this reference (yolov7-tiny's set)")
            mod.f, mod.i = f, i
            layers.append(mod)
            save.extend(x % i for x in ([f] if isinstance(f, int) else f) if x != -1)
            ch = ch[1:] if i == 0 else ch
            ch.append(c2)
        self.model = nn.Sequential(*layers)
        self.save = sorted(set(save))
        det = self.model[-1]
        det.stride = torch.tensor([8.0, 16.0, 32.0])

    def forward(self, x):
        y = []
        for m in self.model:
            if m.f != -1:
                x = y[m.f] if isinstance(m.f, int) else [x if j == -1 else y[j] for j in m.f]
            x = m(x)
            y.append(x if m.i in self.save else None)
        return x

    def fuse(self):
        for m in self.model:
            if isinstance(m, (Conv, IDetect)):
                m.fuse()
        return self


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", required=True)
    ap.add_argument("--imgsz", type=int, default=640)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--iters", type=int, default=10)
    ap.add_argument("--warmup", type=int, default=2)
    ap.add_argument("--nc", type=int, default=80)
    ap.add_argument("--extra", type=int, default=0, help="extra outputs per anchor (1 = distance)")
    ap.add_argument("--fuse", action="store_true")
    ap.add_argument("--channels-last", action="store_true")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(0)
    m = Model(a.model, a.nc, a.extra).eval()
    print("params", sum(p.numel() for p in m.parameters()), flush=True)
    if a.fuse:
        m.fuse()
    x = torch.rand(1, 3, a.imgsz, a.imgsz)
    if a.channels_last:
        m = m.to(memory_format=torch.channels_last)
        x = x.contiguous(memory_format=torch.channels_last)
    times = []
    with torch.inference_mode():
        for k in range(a.warmup + a.iters):
            t = time.perf_counter()
            out = m(x)
            dt = time.perf_counter() - t
            if k >= a.warmup:
                times.append(dt)
    med = statistics.median(times) * 1000
    print(f"output {list(out.shape)}")
    print(f"forward median_ms {med:.1f} fps {1000 / med:.2f}")


if __name__ == "__main__":
    main()
