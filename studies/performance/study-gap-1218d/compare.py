"""The gap study of 1218d against 1218c's, run by run, from the two run caches:

    python3 compare.py /tmp/study-gap-1218c/gap/runs /tmp/study-gap-1218d/gap/runs

Counts the runs both made and whether their results are the same (spreads and step counts),
and the core-seconds by kind of run: the ladder's ends that the walk no longer runs, the
rolling-resistance and surface-tension runs (pair terms on lanes), and the others."""
import glob, json, sys


def load(d):
    return {json.load(open(f))['key']: json.load(open(f))['outcome'] for f in glob.glob(d + '/*.json')}


old, new = load(sys.argv[1]), load(sys.argv[2])
common = set(old) & set(new)
same = sum(old[k]['spread_mm'] == new[k]['spread_mm'] and old[k]['steps'] == new[k]['steps']
           for k in common)
cs = lambda r, ks: sum(r[k]['wall_time_s'] for k in ks)
print(f"runs: old {len(old)}, new {len(new)}, both {len(common)}, same results {same}")
print(f"core-seconds: old {cs(old, old):.0f}, new {cs(new, new):.0f}; "
      f"old runs the new study does not make {cs(old, set(old) - common):.0f} ({len(set(old) - common)} runs)")
for name, pick in (('rolling resistance', lambda k: 'rolling' in k),
                   ('surface tension', lambda k: 'surface_tension' in k),
                   ('the others', lambda k: 'rolling' not in k and 'surface_tension' not in k)):
    ks = [k for k in common if pick(k)]
    print(f"{name}: {len(ks)} runs, old {cs(old, ks):.0f} core-s, new {cs(new, ks):.0f}, "
          f"{cs(old, ks) / cs(new, ks):.2f}x")
