#!/usr/bin/env python3
"""How the benchmark's observation times were chosen (docs/gap.md), from the candidate grids
alone (no case runs): for each effect at a grid strength and each interior f_s of the grid,
the effect's change of every observation of the five tests, in units of sigma = 5 % of the
value (the vector d), and the part of d that a change of f_s cannot mimic (d minus its
least-squares projection on the f_s direction, from the neighbouring f_s grid points). The
second number decides whether re-calibrating f_s can absorb the effect.

    python3 studies/gap-bench-v3/seed1/signatures.py [RUNS_DIR]
"""
import collections, glob, json, math, re, sys

runs_dir = sys.argv[1] if len(sys.argv) > 1 else "studies/gap-bench-v3/runs"


def at(h, t):
    ts, v = h["t_s"], h["value"]
    for k, x in enumerate(ts):
        if x >= t:
            if k == 0:
                return v[0]
            u = (t - ts[k - 1]) / (x - ts[k - 1])
            return v[k - 1] * (1 - u) + v[k] * u
    return v[-1]


runs = collections.defaultdict(list)
for f in glob.glob(f"{runs_dir}/b3-*.json"):
    j = json.load(open(f))
    o = j["outcome"]
    m = re.match(r"b3-t(\d)-fs-([\d.]+)-s(\d+)(?:-(.*)-([\d.]+))?$", j["key"])
    if o is None or m is None or int(m.group(3)) >= 1000:
        continue
    t, fs, _, eff, v = m.groups()
    runs[(int(t), float(fs), eff, v)].append(o)

FS = [60.0, 84.0, 120.0, 170.0, 240.0]
EFFECTS = [
    ("effects.rolling_resistance", "1.2000"),
    ("effects.plate_slip", "0.4000"),
    ("effects.plate_slip", "0.8000"),
    ("effects.mould_adhesion", "50.0000"),
    ("effects.mould_adhesion", "100.0000"),
    ("procedure.lift_speed", "0.1200"),
    ("procedure.lift_speed", "0.0500"),
]


def mean(os, times):
    v = [[o["mean_diameter_mm"]] + [at(o["history"], t) for t in times] for o in os]
    return [sum(x[i] for x in v) / len(v) for i in range(len(v[0]))]


def signature(eff, val, times):
    out = []
    for k, fs in enumerate(FS[1:-1], 1):
        d, g = [], []
        for t in range(5):
            b = mean(runs[(t, fs, None, None)], times)
            e = mean(runs[(t, fs, eff, val)], times)
            lo = mean(runs[(t, FS[k - 1], None, None)], times)
            hi = mean(runs[(t, FS[k + 1], None, None)], times)
            for i in range(len(b)):
                s = 0.05 * b[i]
                d.append((e[i] - b[i]) / s)
                g.append((hi[i] - lo[i]) / s)
        c = sum(x * y for x, y in zip(d, g)) / sum(y * y for y in g)
        r = [x - c * y for x, y in zip(d, g)]
        out.append(f"{math.sqrt(sum(x * x for x in d)):.1f}/{math.sqrt(sum(x * x for x in r)):.1f}")
    return " ".join(out)


designs = [[], [0.3, 0.6], [0.2, 0.4], [0.1, 0.2, 0.3]]
print("| effect | " + " | ".join("final" + "".join(f" + {t} s" for t in d) for d in designs) + " |")
print("|---|" + "---|" * len(designs))
for eff, val in EFFECTS:
    print(f"| {eff.split('.')[1]} {float(val):g} | " + " | ".join(signature(eff, val, d) for d in designs) + " |")
