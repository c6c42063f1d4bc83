#!/usr/bin/env python3
"""The ratio to the faster peer, run after run: every `scmflow bench --peers` log in this folder
(peers-*.log, in the order of their names, which is the order they were made), as a table and
as an SVG figure (stdlib only).

usage (from the repository root):
    python3 studies/performance/plot_peers.py                 # the table (markdown)
    python3 studies/performance/plot_peers.py docs/performance-peers.svg

The first point is the comparison issue 16 was filed with (its own table), not a log here.
"""
import glob
import os
import re
import sys
from statistics import median

HERE = os.path.dirname(os.path.abspath(__file__))
SERIES = [("A", 1), ("A", 2), ("B", 1), ("B", 2)]
COLOURS = {("A", 1): "#1f77b4", ("A", 2): "#9ecae1", ("B", 1): "#d62728", ("B", 2): "#fc9272"}
# Issue 16's own table (before any of its work): scmflow / the faster peer.
FILED = {("A", 1): 3.38 / 3.53, ("A", 2): 4.51 / 5.68, ("B", 1): 3.40 / 3.04, ("B", 2): 5.75 / 5.61}
ROW = re.compile(r"^([AB])\s+([12])\s+([\d.]+)\s+([\d.]+|—|-)\s+([\d.]+|—|-)\s+([\d.]+)x")


def runs():
    """(label, {(case, threads): (scmflow, lammps, liggghts, ratio)}) per log, in order."""
    out = [("filed", {k: (None, None, None, v) for k, v in FILED.items()})]
    for path in sorted(glob.glob(os.path.join(HERE, "peers-*.log"))):
        name = os.path.basename(path)
        if name.endswith(".runs.log") or not re.match(r"peers-\d{4}[a-z]?\.log$", name):
            continue
        rows = {}
        for line in open(path, encoding="utf-8"):
            m = ROW.match(line)
            if m:
                num = lambda s: float(s) if s[0].isdigit() else None
                rows[(m.group(1), int(m.group(2)))] = (
                    num(m.group(3)), num(m.group(4)), num(m.group(5)), float(m.group(6)))
        # The early logs (and a run stopped before its end) hold only the progress lines for
        # some cases: those come from the medians of their runs.
        for k, v in from_progress(path).items():
            rows.setdefault(k, v)
        if rows:
            out.append((name[len("peers-"):-len(".log")], rows))
    return out


OURS = re.compile(r"^\s+([AB]) \w+ \w+ threads=([12]) .*?: ([\d.]+) M particle-steps/s")
PEER = re.compile(r"^\s+([AB]) (LAMMPS|LIGGGHTS) ranks=([12]) .*?: ([\d.]+) M particle-steps/s")


def from_progress(path):
    """The medians of a log's progress lines, per (case, threads)."""
    got = {}
    for line in open(path, encoding="utf-8"):
        m = OURS.match(line)
        if m:
            got.setdefault((m.group(1), int(m.group(2))), {}).setdefault("scmflow", []).append(float(m.group(3)))
        m = PEER.match(line)
        if m:
            got.setdefault((m.group(1), int(m.group(3))), {}).setdefault(m.group(2), []).append(float(m.group(4)))
    rows = {}
    for k, runs in got.items():
        if "scmflow" not in runs or not ("LAMMPS" in runs or "LIGGGHTS" in runs):
            continue
        med = {who: median(v) for who, v in runs.items()}
        best = max(v for who, v in med.items() if who != "scmflow")
        rows[k] = (med["scmflow"], med.get("LAMMPS"), med.get("LIGGGHTS"), med["scmflow"] / best)
    return rows


def table(data):
    print("| run | A, 1 thread | A, 2 threads | B, 1 thread | B, 2 threads |")
    print("|---|---|---|---|---|")
    for label, rows in data:
        cells = [f"{rows[k][3]:.2f}×" if k in rows else "—" for k in SERIES]
        print(f"| {label} | " + " | ".join(cells) + " |")


def svg(data, path):
    w, h = 760, 360
    left, right, top, bottom = 60, 150, 30, 60
    ymax = 2.4
    n = len(data)
    x_of = lambda i: left + (w - left - right) * (i / max(n - 1, 1))
    y_of = lambda v: top + (h - top - bottom) * (1 - v / ymax)
    parts = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" '
        f'font-family="sans-serif" font-size="12">',
        f'<rect width="{w}" height="{h}" fill="white"/>',
        f'<text x="{left}" y="18" font-size="14">scmflow against the faster of LAMMPS and LIGGGHTS '
        f'(medians of each `bench --peers` run)</text>',
    ]
    for v in [0.0, 0.5, 1.0, 1.5, 2.0]:
        y = y_of(v)
        dash = ' stroke-dasharray="6,4"' if v == 2.0 else ""
        colour = "#444" if v in (1.0, 2.0) else "#ddd"
        parts.append(f'<line x1="{left}" y1="{y:.1f}" x2="{w - right}" y2="{y:.1f}" '
                     f'stroke="{colour}"{dash}/>')
        parts.append(f'<text x="{left - 8}" y="{y + 4:.1f}" text-anchor="end">{v:.1f}×</text>')
    parts.append(f'<text x="{w - right + 4}" y="{y_of(2.0) + 4:.1f}">target 2×</text>')
    parts.append(f'<text x="{w - right + 4}" y="{y_of(1.0) + 4:.1f}">parity</text>')
    for i, (label, _) in enumerate(data):
        x = x_of(i)
        parts.append(f'<text x="{x:.1f}" y="{h - bottom + 16}" text-anchor="end" '
                     f'transform="rotate(-45 {x:.1f} {h - bottom + 16})">{label}</text>')
    for k in SERIES:
        pts = [(x_of(i), y_of(rows[k][3])) for i, (_, rows) in enumerate(data) if k in rows]
        colour = COLOURS[k]
        parts.append('<polyline fill="none" stroke="%s" stroke-width="2" points="%s"/>'
                     % (colour, " ".join(f"{x:.1f},{y:.1f}" for x, y in pts)))
        for x, y in pts:
            parts.append(f'<circle cx="{x:.1f}" cy="{y:.1f}" r="3" fill="{colour}"/>')
    for r, k in enumerate(SERIES):
        y = top + 60 + 20 * r
        parts.append(f'<line x1="{w - right + 10}" y1="{y}" x2="{w - right + 30}" y2="{y}" '
                     f'stroke="{COLOURS[k]}" stroke-width="2"/>')
        parts.append(f'<text x="{w - right + 36}" y="{y + 4}">{k[0]}, {k[1]} thread{"s" if k[1] > 1 else ""}</text>')
    parts.append(f'<text x="{left}" y="{h - 6}" fill="#555">Each run in its own hour: one step code '
                 f'(1223c, 1223d) gave A at 1 thread 1.93× and 2.10×, B 1.38× and 1.71×.</text>')
    parts.append("</svg>")
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(parts) + "\n")


if __name__ == "__main__":
    data = runs()
    if len(sys.argv) > 1:
        svg(data, sys.argv[1])
    else:
        table(data)
