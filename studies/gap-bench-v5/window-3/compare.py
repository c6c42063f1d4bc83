"""Case by case: the v5 benchmark's verdicts with the grid method's default window of five f_s
values against the window of three (--f-s-levels 3), both from v5's cache.

    python3 studies/gap-bench-v5/window-3/compare.py
"""
import json
import os

here = os.path.dirname(os.path.abspath(__file__))
five = json.load(open(os.path.join(here, "..", "benchmark.json")))
three = json.load(open(os.path.join(here, "benchmark.json")))
print("| case | hidden | moves (σ), 5 / 3 | verdict, 5 levels | verdict, 3 levels |")
print("|---|---|---|---|---|")
n = c5 = c3 = same = 0
for k, (a, b) in enumerate(zip(five["cases"], three["cases"])):
    same += a["verdict"] == b["verdict"]
    if not a["counted"]:
        continue
    n += 1
    c5 += a["correct"]
    c3 += b["correct"]
    mark = lambda c: ("right" if c["correct"] else "wrong")
    print(
        f"| {k} | {a['hidden']} | {a['max_effect_sigma']:.1f} / {b['max_effect_sigma']:.1f} "
        f"| {a['verdict']} ({mark(a)}) | {b['verdict']} ({mark(b)}) |"
    )
print()
print(
    f"Cases counted with five levels: {n}; right with five {c5}, with three {c3}; "
    f"the same verdict in {same} of {len(five['cases'])} cases; "
    f"DEM runs asked for: {five['dem_runs']} and {three['dem_runs']}."
)
