#!/usr/bin/python3
"""The include graph of lib/'s layers as Graphviz dot: an edge A -> B for each layer B that a
file of lib/A includes, labelled with the number of such includes. Edges that cmake/layers.cmake
does not allow are drawn red (with --allowed). Usage:
    scripts/layer-graph.py [--root DIR] [--allowed cmake/layers.cmake] [--title T] > graph.dot
    dot -Tpng graph.dot -o docs/architecture-layers.png
"""
import argparse
import collections
import os
import re

INCLUDE = re.compile(r'^\s*#\s*include\s*"([A-Za-z0-9_]+)/')
ALLOWED = re.compile(r'^set\(ROBUS_LAYER_ALLOWED_(\w+)\s*(.*)\)\s*$')


def include_graph(root):
    edges = collections.Counter()
    layers = set()
    lib = os.path.join(root, "lib")
    for layer in sorted(os.listdir(lib)):
        folder = os.path.join(lib, layer)
        if not os.path.isdir(folder):
            continue
        layers.add(layer)
        for name in os.listdir(folder):
            if not name.endswith((".h", ".cpp")):
                continue
            with open(os.path.join(folder, name), encoding="utf-8") as f:
                for line in f:
                    m = INCLUDE.match(line)
                    if m and m.group(1) != layer:
                        edges[(layer, m.group(1))] += 1
    return layers, edges


def allowed_table(path):
    table = {}
    with open(path, encoding="utf-8") as f:
        for line in f:
            m = ALLOWED.match(line.strip())
            if m:
                table[m.group(1)] = set(m.group(2).replace('"', "").split())
    return table


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", default=".")
    ap.add_argument("--allowed", help="cmake/layers.cmake: draw forbidden edges red")
    ap.add_argument("--title", default="")
    a = ap.parse_args()
    layers, edges = include_graph(a.root)
    table = allowed_table(a.allowed) if a.allowed else None
    print("digraph layers {")
    print('  rankdir=BT; node [shape=box, style="rounded,filled", fillcolor="#eef3fb", fontname="Helvetica"];')
    print('  edge [color="#5b6f8f", fontname="Helvetica", fontsize=9, arrowsize=0.7];')
    if a.title:
        print(f'  labelloc=t; fontname="Helvetica"; label="{a.title}";')
    for layer in sorted(layers):
        print(f'  "{layer}";')
    for (src, dst), n in sorted(edges.items()):
        bad = table is not None and dst not in table.get(src, set())
        style = ' color="#d62728", penwidth=2.2, fontcolor="#d62728"' if bad else ""
        print(f'  "{src}" -> "{dst}" [label="{n}"{style}];')
    print("}")


if __name__ == "__main__":
    main()
