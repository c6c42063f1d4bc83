"""Tables of the v4 benchmark for docs/gap.md, from benchmark.json.

    python3 studies/gap-bench-v4/summarise.py [studies/gap-bench-v4/benchmark.json]
"""
import json
import statistics
import sys

b = json.load(open(sys.argv[1] if len(sys.argv) > 1 else "studies/gap-bench-v4/benchmark.json"))
cases = b["cases"]
counted = [c for c in cases if c["counted"]]
eff = [c for c in counted if c["hidden"] not in ("none", "viscous_shear")]
print(f"**{len(cases)} cases, {b['counted']} counted** ({len(eff)} library effects moving some "
      f"observation by > 3σ, {sum(c['hidden'] == 'none' for c in counted)} none, "
      f"{sum(c['hidden'] == 'viscous_shear' for c in counted)} out of library): "
      f"**{100 * b['correct_rate']:.0f} % correct** "
      f"({sum(c['correct'] for c in counted)} of {len(counted)}); effects named in none-cases: "
      f"{b['none_named_in_none_cases']}; {b['dem_runs']} DEM runs.\n")
print("Confusion over the counted cases (rows hidden, columns verdict):\n")
cols = b["verdict_labels"]
print("| hidden \\ verdict | " + " | ".join(cols) + " | not counted |")
print("|---|" + "---|" * (len(cols) + 1))
for i, l in enumerate(b["labels"]):
    nc = sum(1 for c in cases if c["hidden"] == l and not c["counted"])
    print(f"| {l} | " + " | ".join(str(x) for x in b["confusion"][i]) + f" | {nc} |")
right = [c["shrink"] for c in counted if c["correct"] and c["hidden"] not in ("none", "viscous_shear")]
if right:
    print(f"\nWhere the hidden candidate was named, it shrank the left-out RMS by "
          f"{100 * min(right):.0f}–{100 * max(right):.0f} % (median {100 * statistics.median(right):.0f} %).")
print("\nEvery counted miss, and the cases not counted:\n")
print("| case | hidden | strength | true f_s | calibrated f_s | moves (σ) | verdict | base Σz² / gate |")
print("|---|---|---|---|---|---|---|---|")
for k, c in enumerate(cases):
    if c["counted"] and c["correct"]:
        continue
    cal = "—" if c["calibrated_f_s"] is None else "%.1f" % c["calibrated_f_s"]
    chi = "—" if c["base_loo_chi2"] is None else "%.1f / %.1f" % (c["base_loo_chi2"], c["noise_gate"])
    named = c["verdict"] not in ("none", "unexplained")
    verdict = c["verdict"] + (" (does not explain)" if named and not c["explains"] else "")
    verdict += "" if c["counted"] else " (not counted)"
    print(f"| {k} | {c['hidden']} | {c['strength']:.3g} | {c['true_f_s']:.1f} | {cal} | "
          f"{c['max_effect_sigma']:.1f} | {verdict} | {chi} |")
