#!/usr/bin/env python3
"""Reduce `scmflow bench --json` output (one or more documents on stdin) to a-vs-b lines (stdlib only).
usage: ... | python3 studies/performance/a-vs-b.py REP"""
import json, sys

rep = sys.argv[1] if len(sys.argv) > 1 else "1"
text, dec, i = sys.stdin.read(), json.JSONDecoder(), 0
while i < len(text):
    if text[i].isspace():
        i += 1
        continue
    doc, i = dec.raw_decode(text, i)
    for c in doc["cases"]:
        st, ns, k = c["stage_ns"], c["ns_per_particle_step"], c["contacts_per_element"]
        print(f"rep {rep} {c['name']} {c['elements']} {c['steps']} ns {ns:.2f} "
              f"[int {st[0]:.1f} reb {st[1]:.1f} pair {st[2]:.1f} el {st[3]:.1f}] "
              f"contacts/el {k:.3f} pairs/el {c['pairs_per_element']:.3f} rebuilds {c['rebuilds']} "
              f"B/el {c['bytes_per_element']:.0f} ns/contact {ns / k:.1f} {c['state_digest']}")
