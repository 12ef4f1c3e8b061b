#!/usr/bin/env python3
"""Catch2 test names that ctest can run by name.

catch_discover_tests registers each TEST_CASE under its name, and CMake
splits a name at ';' (a list separator): the pieces then select no test, and
ctest reports a pass for a test that never ran. A ']' in a name merges it
with the names after it into one such entry. A name that starts with '-'
reads as an option. This check fails on either, naming file and line.

  python3 scripts/check_test_names.py [ROOT]
"""
import pathlib
import re
import sys

NAME = re.compile(r'TEST_CASE\(\s*"((?:[^"\\]|\\.)*)"')


def main() -> int:
    root = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else ".")
    bad = []
    for path in sorted((root / "tests").rglob("*.cpp")):
        text = path.read_text(encoding="utf-8", errors="replace")
        for m in NAME.finditer(text):
            name = m.group(1)
            line = text.count("\n", 0, m.start()) + 1
            if ";" in name:
                bad.append(f"{path}:{line}: test name has ';' (ctest splits it; the pieces run nothing): {name}")
            elif "[" in name or "]" in name:
                bad.append(f"{path}:{line}: test name has '[' or ']' (test discovery merges the names around it): {name}")
            elif name.startswith("-"):
                bad.append(f"{path}:{line}: test name starts with '-' (read as an option): {name}")
    for b in bad:
        print(b)
    if bad:
        return 1
    print("check_test_names: every test name runs under ctest")
    return 0


if __name__ == "__main__":
    sys.exit(main())
