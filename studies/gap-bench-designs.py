"""The gap benchmark's cases under each grid design, side by side, from the benchmark.json files the
offline re-analyses wrote (studies/gap-bench-v5/designs/, studies/gap-bench-v6/designs/):

    python3 studies/gap-bench-designs.py studies/gap-bench-v5
    python3 studies/gap-bench-designs.py studies/gap-bench-v6

DIR/benchmark.json is the benchmark made with the design of its day (5 f_s levels, 2 strengths);
DIR/designs/lLsS.json the same cases re-analysed offline from its cache with --f-s-levels L
--strengths S. Cases are counted as the benchmark itself counted them."""
import glob, json, os, sys

d = sys.argv[1]
designs = {"l5s2": json.load(open(os.path.join(d, "benchmark.json")))}
for f in sorted(glob.glob(os.path.join(d, "designs", "*.json"))):
    designs[os.path.basename(f)[:-5]] = json.load(open(f))
base = designs["l5s2"]
counted = [k for k, c in enumerate(base["cases"]) if c["counted"]]
names = list(designs)
print("| case | hidden | moves (σ) | " + " | ".join(names) + " |")
print("|---|---|---|" + "---|" * len(names))
for k in counted:
    c = base["cases"][k]
    cells = [f"{x['cases'][k]['verdict']} {'✓' if x['cases'][k]['correct'] else '✗'}" for x in designs.values()]
    print(f"| {k} | {c['hidden']} | {c['max_effect_sigma']:.1f} | " + " | ".join(cells) + " |")
print()
print("| design | right of the counted | same verdict as l5s2 | effects named in none-cases | DEM runs |")
print("|---|---|---|---|---|")
for n, x in designs.items():
    right = sum(x["cases"][k]["correct"] for k in counted)
    same = sum(x["cases"][k]["verdict"] == base["cases"][k]["verdict"] for k in range(len(base["cases"])))
    alarms = sum(c["hidden"] == "none" and c["verdict"] != "none" for c in x["cases"])
    print(f"| {n} | {right} of {len(counted)} | {same} of {len(base['cases'])} | {alarms} | {x['dem_runs']} |")
