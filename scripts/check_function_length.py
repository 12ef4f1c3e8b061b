#!/usr/bin/env python3
"""Fails when a C++ function in the given folders is longer than --max lines.

  python3 scripts/check_function_length.py [--max 60] [DIR_OR_FILE ...]   (default: src/engine)

A brace counter, not a parser: comments, strings, character literals and
preprocessor lines are blanked out, then every `{` whose enclosing scope is a namespace, class or
struct (or the file) and whose header has a parameter list opens a function;
its length runs from the header's first line to the closing brace. Lambdas
and local classes count towards the function they are in.
"""
import argparse
import pathlib
import re
import sys

SCOPE_RE = re.compile(r"\b(namespace|class|struct|union|enum)\b[^()]*$|\bextern\s+\"C\"\s*$")
NOT_FUNCTION_RE = re.compile(r"^\s*(if|for|while|switch|catch|do|else|return)\b|=\s*$|=\s*\[")


def blank_comments_and_strings(text):
    out, i, n = [], 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif text.startswith('R"', i):  # raw string: R"delim( ... )delim"
            m = re.match(r'R"([^(\s]*)\(', text[i:])
            end = text.find(")" + m.group(1) + '"', i) if m else -1
            j = n if end < 0 else end + len(m.group(1)) + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif c in "\"'":
            j = i + 1
            while j < n and text[j] != c:
                j += 2 if text[j] == "\\" else 1
            out.append(c + re.sub(r"[^\n]", " ", text[i + 1:j]) + c)
            i = j + 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def functions(path):
    """Yields (name, first_line, last_line) of each function defined in `path`."""
    text = blank_comments_and_strings(path.read_text())
    # Preprocessor lines are no part of a header (`#if defined(X)` has a parameter list's look).
    text = re.sub(r"(?m)^[ \t]*#.*$", lambda m: " " * len(m.group(0)), text)
    stack = []  # per open brace: "scope", "function" or "block"
    header_start = 0  # offset just after the last ; { or } at scope level
    starts = []
    for i, c in enumerate(text):
        if c == "{":
            header = text[header_start:i]
            in_scope = all(k == "scope" for k in stack)
            if in_scope and SCOPE_RE.search(header.strip()) and "(" not in header.split("{")[-1].split(":")[0]:
                stack.append("scope")
            elif in_scope and ")" in header and not NOT_FUNCTION_RE.search(header.strip()):
                stack.append("function")
                first = header_start + (len(header) - len(header.lstrip()))
                starts.append((header.strip(), text.count("\n", 0, first) + 1))
            else:
                stack.append("block" if not in_scope else "scope")
            header_start = i + 1
        elif c == "}":
            kind = stack.pop() if stack else "scope"
            if kind == "function":
                sig, first = starts.pop()
                name = re.sub(r"\s+", " ", sig.split("(")[0]).split(" ")[-1]
                yield name, first, text.count("\n", 0, i) + 1
            header_start = i + 1
        elif c == ";" and all(k == "scope" for k in stack):
            header_start = i + 1


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max", type=int, default=60)
    ap.add_argument("paths", nargs="*", default=["src/engine"])
    a = ap.parse_args()
    files = []
    for p in map(pathlib.Path, a.paths):
        files += sorted(p.rglob("*.cpp")) + sorted(p.rglob("*.hpp")) if p.is_dir() else [p]
    long_ones = []
    for f in files:
        for name, first, last in functions(f):
            if last - first + 1 > a.max:
                long_ones.append(f"{f}:{first}: {name} is {last - first + 1} lines (max {a.max})")
    for line in long_ones:
        print(line)
    if long_ones:
        return 1
    print(f"check_function_length: no function over {a.max} lines in {len(files)} file(s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
