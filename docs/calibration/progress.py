"""Success per planner and map (and per cell) of a results directory's episodes.csv, while a
calibration suite is still running: ``python docs/calibration/progress.py DIR``."""
import collections
import csv
import sys

rows = list(csv.DictReader(open(f"{sys.argv[1]}/episodes.csv")))
cells = collections.defaultdict(list)
for r in rows:
    cells[(r["map"], r["planner"], int(r["obstacles"]), float(r["speed"]))].append(r)
per_map = collections.defaultdict(list)
for (m, p, n, v), rs in sorted(cells.items()):
    ok = sum(int(r["success"]) for r in rs)
    per_map[(m, p)].append(100 * ok / len(rs))
    reasons = collections.Counter(r["reason"] for r in rs)
    print(f"{m:7s} {p:4s} {n:3d} {v:.1f}: {ok}/{len(rs)} success, collisions {sum(int(r['collisions']) for r in rs)}, {dict(reasons)}")
for (m, p), s in sorted(per_map.items()):
    print(f"{m:7s} {p:4s}: mean success over {len(s)} cells {sum(s) / len(s):.1f} %")
