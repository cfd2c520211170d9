#!/usr/bin/python3
"""The longest function definitions in C++ sources (lines from the signature to its closing
brace), for keeping functions short. A definition is a line at column 0 that is not a type,
namespace or preprocessor line and opens a brace that closes at column 0 (the style of lib/:
namespaces not indented). Methods defined inside a class body are not counted.
    scripts/longest-functions.py [--top 10] lib
"""
import argparse
import os
import re

NOT_FUNCTION = re.compile(r"^(namespace|class|struct|enum|union|extern|template\s*<[^>]*>\s*(class|struct)|#|//|using|typedef)\b")


def functions(path):
    with open(path, encoding="utf-8") as f:
        lines = f.read().split("\n")
    out = []
    i = 0
    while i < len(lines):
        line = lines[i]
        if line and not line[0].isspace() and not NOT_FUNCTION.match(line) and "(" in line and not line.rstrip().endswith(";"):
            # the signature may span lines up to the opening brace
            j = i
            while j < len(lines) and "{" not in lines[j] and not lines[j].rstrip().endswith(";"):
                j += 1
            if j < len(lines) and "{" in lines[j]:
                k = j
                if not lines[j].rstrip().endswith("}"):  # one-line bodies are short
                    k = j + 1
                    while k < len(lines) and not lines[k].startswith("}"):
                        k += 1
                name = re.sub(r"\s+", " ", line.split("(")[0]).strip()
                out.append((k - i + 1, name, i + 1))
                i = k + 1
                continue
        i += 1
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dirs", nargs="+")
    ap.add_argument("--top", type=int, default=10)
    a = ap.parse_args()
    found = []
    for d in a.dirs:
        for root, _, names in os.walk(d):
            for n in names:
                if n.endswith(".cpp"):
                    p = os.path.join(root, n)
                    found += [(length, p, line, name) for length, name, line in functions(p)]
    found.sort(reverse=True)
    for length, p, line, name in found[: a.top]:
        print(f"{length:5d}  {p}:{line}  {name}")


if __name__ == "__main__":
    main()
