#!/usr/bin/env python3
"""Per-op time of one profiled forward pass (`omnidist bench --profile DIR`).

    python3 bench/profile_summary.py DIR/fused+channels-last.json DIR/fused+channels-last+bf16.json

Prints, for each trace, the top-level ops (those not nested inside another
op on the same thread) summed by name: total ms, share and call count.
"""
import json
import sys
from collections import defaultdict


def top_level(events):
    ev = sorted((e for e in events if e.get("ph") == "X"), key=lambda e: (e.get("tid"), e["ts"], -e["dur"]))
    out, end = [], {}
    for e in ev:
        t = e.get("tid")
        if e["ts"] >= end.get(t, -1):
            out.append(e)
            end[t] = e["ts"] + e["dur"]
    return out


def main(paths, top=12):
    for p in paths:
        data = json.load(open(p))
        events = data["traceEvents"] if isinstance(data, dict) else data
        tot, cnt = defaultdict(float), defaultdict(int)
        for e in top_level(events):
            tot[e["name"]] += e["dur"] / 1000.0
            cnt[e["name"]] += 1
        s = sum(tot.values())
        print(f"\n{p}: {s:.1f} ms in top-level ops")
        print(f"| op | ms | share | calls |\n|---|---|---|---|")
        for name, ms in sorted(tot.items(), key=lambda kv: -kv[1])[:top]:
            print(f"| {name} | {ms:.1f} | {100 * ms / s:.1f} % | {cnt[name]} |")


if __name__ == "__main__":
    main(sys.argv[1:])
