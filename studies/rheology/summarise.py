#!/usr/bin/env python3
"""The map table of docs/rheology.md from studies/rheology/map/*/flow-curve.json.

Usage: python3 studies/rheology/summarise.py > docs/rheology-map.md
"""
import glob
import json
import os

here = os.path.dirname(os.path.abspath(__file__))
rows = []
for f in sorted(glob.glob(os.path.join(here, "map", "*", "flow-curve.json"))):
    d = json.load(open(f))
    m, c, b, h = d["material"], d["cell"], d.get("bingham"), d.get("herschel_bulkley")
    pts = d["points"]
    low = min(pts, key=lambda p: p["rate_nominal"])
    pres = [p["normal_stress_pa"] for p in pts]
    rows.append((
        os.path.basename(os.path.dirname(f)), m["shear_dashpot"], m["f_s_pa"], m["h"],
        m["plastic_viscosity_pa_s"], b, h, low, min(pres), max(pres), d["wall_s"],
        c["set_pressure_pa"],
    ))

print("# Rheometer map (generated)\n")
print("Made by `python3 studies/rheology/summarise.py > docs/rheology-map.md` from the flow curves "
      "of `studies/rheology/run-map.sh` (default cell 8 × 8 × 7 FCC cubes, 1,792 elements; rates "
      "20, 10, 5, 2, 1 1/s, highest first; Bingham fit on the bulk rate). ± is one standard error.\n")
print("| point | dashpot | f_s [Pa] | h | η_p target [Pa·s] | set p [Pa] | Bingham τ0 [Pa] | Bingham η_p [Pa·s] "
      "| HB τ0 [Pa] | HB n | τ at the lowest rate [Pa] | plate σ range [Pa] | wall time [s] |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for (name, dash, fs, hh, eta, b, h, low, pmin, pmax, wall, pset) in rows:
    bt = f"{b['tau0_pa']:.1f} ± {b['tau0_se_pa']:.1f}" if b else "—"
    be = f"{b['eta_p_pa_s']:.2f} ± {b['eta_p_se_pa_s']:.2f}" if b else "—"
    ht = f"{h['tau0_pa']:.1f}" if h else "—"
    hn = f"{h['n']:.2f} ({h['n_interval'][0]:.2f}–{h['n_interval'][1]:.2f})" if h else "—"
    print(f"| {name} | {dash} | {fs:g} | {hh:g} | {eta:g} | {pset:g} | {bt} | {be} | {ht} | {hn} | "
          f"{low['tau_pa']:.1f} at {low['rate_bulk']:.2f} 1/s | {pmin:.0f}–{pmax:.0f} | {wall:.0f} |")
