#!/usr/bin/env python3
"""Print the tables of docs/performance.md from the JSON files run.sh wrote (stdlib only)."""
import json, os, sys
from statistics import median

# The folder of the JSON files: this one, or the one given (a compare.sh run with OUT=DIR).
here = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.abspath(__file__))

def load(name):
    p = os.path.join(here, name)
    return json.load(open(p)) if os.path.exists(p) else None

STAGES = ["integrate", "rebuild", "pairs", "elements", "checks"]

def stage_table(title, cases):
    print(f"\n{title}\n")
    print("| case | threads | M p-steps/s | ns/p-step | " + " | ".join(STAGES) + " | B/element | rebuilds |")
    print("|---|---|---|---|" + "---|" * len(STAGES) + "---|---|")
    for c in cases:
        ns = c.get("stage_ns")
        if ns is None:  # the binary before this work reported fractions of four stages
            fr = c["stage_fraction"] + [0.0] * (5 - len(c["stage_fraction"]))
            ns = [f * c["ns_per_particle_step"] for f in fr]
        print(f"| {c['name']} | {c['threads']} | {c['particle_steps_per_s']/1e6:.2f} | "
              f"{c['ns_per_particle_step']:.0f} | " + " | ".join(f"{v:.1f}" for v in ns) +
              f" | {c['bytes_per_element']:.0f} | {c['rebuilds']} |")

def load_lines(name):
    """Interleaved repeats (compare.sh): the run of median throughput per (case, threads)."""
    p = os.path.join(here, name)
    if not os.path.exists(p):
        return None
    rows = [json.loads(l) for l in open(p) if l.strip()]
    out = []
    for key in sorted({(r["name"], r["threads"]) for r in rows}):
        runs = sorted((r for r in rows if (r["name"], r["threads"]) == key),
                      key=lambda r: r["particle_steps_per_s"])
        m = dict(runs[len(runs) // 2])
        m["repeats"] = [round(r["particle_steps_per_s"] / 1e6, 2) for r in runs]
        out.append(m)
    return {"cases": out}

before = load_lines("before-paper.jsonl") or load("before-paper.json")
after = load_lines("after-paper.jsonl") or load("after-paper.json")
if before and after:
    stage_table("Before (1e4a29a), scmflow's law, ns per particle-step by stage", before["cases"])
    stage_table("After, scmflow's law, ns per particle-step by stage", after["cases"])
    print("\n| case | threads | before M p-steps/s | after | speed-up | repetitions before | after |")
    print("|---|---|---|---|---|---|---|")
    for b, a in zip(before["cases"], after["cases"]):
        print(f"| {a['name']} | {a['threads']} | {b['particle_steps_per_s']/1e6:.2f} | "
              f"{a['particle_steps_per_s']/1e6:.2f} | {a['particle_steps_per_s']/b['particle_steps_per_s']:.2f}x |"
              + (f" {b.get('repeats')} | {a.get('repeats')} |" if 'repeats' in a else " - | - |"))
    for cs, tag in ((before["cases"], "before"), (after["cases"], "after")):
        by = {(c["name"], c["threads"]): c["particle_steps_per_s"] for c in cs}
        for n in ("A", "B"):
            if (n, 1) in by and (n, 2) in by:
                print(f"1 -> 2 threads, {tag}, {n}: {by[(n, 2)] / by[(n, 1)]:.2f}x")

coulomb = load_lines("after-coulomb.jsonl")
if coulomb:
    stage_table("After, the Coulomb law (the peers' physics), ns per particle-step by stage", coulomb["cases"])

peers = load("peers.json")
if peers:
    print("\nPeers, the Coulomb law (the peers' physics), medians of interleaved runs\n")
    print("| case | threads / ranks | scmflow | LAMMPS | LIGGGHTS | ratio to the faster | KE trans [J] scmflow / LAMMPS / LIGGGHTS | max x [m] scmflow / LAMMPS / LIGGGHTS |")
    print("|---|---|---|---|---|---|---|---|")
    for r in peers:
        def med(peer, key):
            v = [p[key] for p in r["peers"] if p["peer"] == peer]
            return median(v) if v else None
        ours = median([s["particle_steps_per_s"] for s in r["scmflow"]])
        ke = median([s["kinetic_translational_j"] for s in r["scmflow"]])
        mx = median([s["max_x_m"] for s in r["scmflow"]])
        f = lambda v, s=1e-6, p=2: "-" if v is None else f"{v*s:.{p}f}"
        ratio = "-" if r["ratio_to_faster"] is None else f"{r['ratio_to_faster']:.2f}x"
        print(f"| {r['case']} | {r['threads']} | {ours/1e6:.2f} | {f(med('lammps','particle_steps_per_s'))} | "
              f"{f(med('liggghts','particle_steps_per_s'))} | {ratio} | "
              f"{ke:.4e} / {f(med('lammps','kinetic_translational_j'),1,4)} / {f(med('liggghts','kinetic_translational_j'),1,4)} | "
              f"{mx:.4f} / {f(med('lammps','max_x_m'),1,4)} / {f(med('liggghts','max_x_m'),1,4)} |")
    for r in peers:
        s = r["scmflow"][0]
        print(f"{r['case']} {r['threads']}: scmflow stages ns " + "/".join(f"{v:.1f}" for v in s["stage_ns"]) +
              f", digest {s['state_digest']}, {s['bytes_per_element']:.0f} B/element, peak RSS {s['peak_rss_bytes']/1e6:.0f} MB")

study = load("study-table2.json")
if study:
    for s in study:
        print(f"\nstudy {s['study']}: {s['wall_s']/60:.1f} min, {s['runs']} runs, exit {s['exit_code']}: {s['command']}")
