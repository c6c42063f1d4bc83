"""Every run of the two gap studies side by side: python3 compare.py OLD_RUNS NEW_RUNS > runs-compared.tsv

OLD_RUNS, NEW_RUNS: the two studies' run caches (--peer-dir .../gap/runs), here
/tmp/study-gap-1218/gap/runs (revision 2, 111d627) and /tmp/study-gap-1218c/gap/runs (revision 3).
Prints the totals and the distribution of the final mean diameter's change to stderr."""
import glob, json, statistics, sys
from collections import Counter


def load(d):
    return {f.split('/')[-1][:-5]: json.load(open(f))['outcome'] for f in glob.glob(d + '/*.json')}


old, new = load(sys.argv[1]), load(sys.argv[2])
print('run\tend_old\tend_new\tfree_old_s\tfree_new_s\tsim_old_s\tsim_new_s\twall_old_s\twall_new_s'
      '\tmean_d_old_mm\tmean_d_new_mm\tbody_fraction_new')
common = sorted(set(old) & set(new))
for k in common:
    a, b = old[k], new[k]
    print('\t'.join(str(x) for x in [
        k, a['end_reason'], b['end_reason'], a['history']['free_at_s'], b['history']['free_at_s'],
        round(a['sim_time_s'], 3), round(b['sim_time_s'], 3), round(a['wall_time_s'], 2),
        round(b['wall_time_s'], 2), round(a['mean_diameter_mm'], 1), round(b['mean_diameter_mm'], 1),
        round(b['main_body_fraction'], 3)]))
for name, r in (('old', old), ('new', new)):
    w = sum(o['wall_time_s'] for o in r.values())
    s = sum(o['sim_time_s'] for o in r.values())
    print(f"{name}: {len(r)} runs, {w:.0f} core-s, {s:.0f} simulated s, "
          f"{dict(Counter(o['end_reason'] for o in r.values()))}", file=sys.stderr)
d = sorted(abs(new[k]['mean_diameter_mm'] - old[k]['mean_diameter_mm']) for k in common)
print(f"{len(common)} in common; |change of the final mean diameter|: median {statistics.median(d):.2f} mm, "
      f"90th percentile {d[int(0.9 * len(d))]:.2f}, largest {d[-1]:.1f}; over 5 mm: "
      f"{sum(x > 5 for x in d)}", file=sys.stderr)
early = sum((old[k]['history']['free_at_s'] or 0) - (new[k]['history']['free_at_s'] or 0) > 0.05 for k in common)
print(f"freed more than 0.05 s earlier: {early}", file=sys.stderr)
