#!/usr/bin/env python3
"""Each code's cost per particle-step on B against A over the same 0.1 s, from the JSON documents
of `scmflow bench --peers --json` (A at --divide 4, then B, repetition after repetition).
usage: python3 studies/performance/peers-a-vs-b.py RUNS.json [RUNS.json ...]   (stdlib only)
Several files: their repetitions pooled, in the order given."""
import statistics, sys

from jsondocs import documents

# Each document is the list of one bench run's cases.
docs = [case for path in sys.argv[1:] for doc in documents(open(path).read()) for case in doc]

# ns per particle-step by (code, case), in the order the runs came.
ns = {}
for d in docs:
    runs = [("scmflow", r["ns_per_particle_step"], r["steps"]) for r in d["scmflow"]]
    runs += [(p["peer"], 1e9 / p["particle_steps_per_s"], p["steps"]) for p in d["peers"]]
    for code, v, steps in runs:
        if steps != 5000:
            sys.exit(f"{d['case']}: {steps} steps, not the 5,000 of 0.1 s; run A with --divide 4")
        ns.setdefault((code, d["case"]), []).append(v)

codes = sorted({c for c, _ in ns}, key=lambda c: (c != "scmflow", c))
print("# ns per particle-step over the same 0.1 s (5,000 steps), one thread / one rank; "
      "B/A per repetition (A and B of one repetition run minutes apart)")
print(f"{'code':10} {'A median':>9} {'B median':>9} {'B/A of medians':>15} {'median B/A':>11}  B/A by repetition")
for c in codes:
    a, b = ns.get((c, "A"), []), ns.get((c, "B"), [])
    if not a or not b:
        continue
    per = [y / x for x, y in zip(a, b)]
    print(f"{c:10} {statistics.median(a):9.1f} {statistics.median(b):9.1f} "
          f"{statistics.median(b) / statistics.median(a):15.2f} {statistics.median(per):11.2f}  "
          + ", ".join(f"{r:.2f}" for r in per))

peers = [c for c in codes if c != "scmflow"]
if "scmflow" in codes and peers:
    print("# scmflow's ratio to the faster peer, by the medians (per repetition in brackets)")
    for case in ("A", "B"):
        ours = ns.get(("scmflow", case), [])
        if not ours:
            continue
        best = [min(v) for v in zip(*(ns[(p, case)] for p in peers if (p, case) in ns))]
        med = statistics.median(best) / statistics.median(ours)
        print(f"{case}: {med:.2f}x (" + ", ".join(f"{b / o:.2f}" for b, o in zip(best, ours)) + ")")
