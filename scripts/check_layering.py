#!/usr/bin/env python3
"""Fails when a file includes the header of a layer it may not use.

  python3 scripts/check_layering.py [ROOT]   (default: the repository)

The layers and what each may include are docs/architecture.md's table
"Layers" (the links of CMakeLists.txt's omnidist_layer calls, followed
through): src/<layer>/ and include/omnidist/<layer>/ may include
"omnidist/<other>/..." only for the layers below; tools/ (the `omnidist`
command) includes only engine, report and core headers, so that what the
command does lives in the engine. Linking alone does not catch a header-only
use of a higher layer; this does.
"""
import pathlib
import re
import sys

BELOW = {
    "core": [],
    "geometry": ["core"],
    "data": ["geometry"],
    "model": ["core"],
    "loss": ["model"],
    "eval": ["geometry", "data", "model"],
    "track": ["eval"],
    "export": ["model"],
    "engine": ["loss", "eval", "track", "data", "export"],
    "api": ["engine"],
    "report": ["core", "eval"],  # eval's headers only (metric names): report links core
}
# tools/ may not reach through the engine: only these, not their closure.
TOOLS = {"engine", "report", "core"}
INCLUDE_RE = re.compile(r'^\s*#\s*include\s+"omnidist/([a-z_]+)/')


def closure(layer, seen=None):
    seen = set() if seen is None else seen
    if layer in seen:
        return seen
    seen.add(layer)
    for d in BELOW.get(layer, []):
        closure(d, seen)
    return seen


def check(path, layer, allowed, problems):
    for n, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
        m = INCLUDE_RE.match(line)
        if m and m.group(1) not in allowed:
            problems.append(f"{path}:{n}: {layer} includes omnidist/{m.group(1)}/ "
                            f"(it may use {', '.join(sorted(allowed))})")


def main():
    root = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else pathlib.Path(__file__).resolve().parent.parent)
    problems, files = [], 0
    for layer in BELOW:
        allowed = closure(layer)
        for base in (root / "src" / layer, root / "include" / "omnidist" / layer):
            for p in sorted(base.rglob("*")) if base.is_dir() else []:
                if p.suffix in (".cpp", ".hpp", ".h"):
                    files += 1
                    check(p, layer, allowed, problems)
    for p in sorted((root / "tools").rglob("*")):
        if p.suffix in (".cpp", ".hpp", ".h"):
            files += 1
            check(p, "tools", TOOLS, problems)
    for line in problems:
        print(line)
    if problems:
        print(f"{len(problems)} include(s) across layers (docs/architecture.md, \"Layers\")")
        return 1
    print(f"layering: {files} files, every include within its layer's reach")
    return 0


if __name__ == "__main__":
    sys.exit(main())
