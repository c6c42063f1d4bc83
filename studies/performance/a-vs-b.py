#!/usr/bin/env python3
"""Reduce `scmflow bench --json` output (one or more documents on stdin) to a-vs-b lines (stdlib only).
usage: ... | python3 studies/performance/a-vs-b.py REP"""
import sys

from jsondocs import documents

rep = sys.argv[1] if len(sys.argv) > 1 else "1"
for doc in documents(sys.stdin.read()):
    for c in doc["cases"]:
        st, ns, k = c["stage_ns"], c["ns_per_particle_step"], c["contacts_per_element"]
        print(f"rep {rep} {c['name']} {c['elements']} {c['steps']} ns {ns:.2f} "
              f"[int {st[0]:.1f} reb {st[1]:.1f} pair {st[2]:.1f} el {st[3]:.1f}] "
              f"contacts/el {k:.3f} pairs/el {c['pairs_per_element']:.3f} rebuilds {c['rebuilds']} "
              f"B/el {c['bytes_per_element']:.0f} ns/contact {f'{ns / k:.1f}' if k else '-'} {c['state_digest']}")
