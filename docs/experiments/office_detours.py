"""What-if analysis behind README's "What the timed-out office episodes have in common" (not part of the
package): per results folder of an office run (episodes.csv + trajectories/), by outcome,
- how many episodes, after first reaching the corridor (y > 11.3 m), went back into the rooms below it
  (y < 10.5 m: the start room x < 5.5 m or the middle room 5.5-11 m, which connect, or a room east of them),
- how many drove at least 3 m back west along the corridor (11 m < y < 14 m) in one stretch.

    python docs/experiments/office_detours.py results/final/drl_office_o10_v0.2 results/final/dwa_office_o10_v0.2
"""
import csv
import json
import sys
from pathlib import Path

import numpy as np

CORRIDOR_REACHED, ROOMS_BELOW, BACK_WEST_M = 11.3, 10.5, 3.0


def longest_westward_run(x: np.ndarray, y: np.ndarray) -> float:
    """Longest distance [m] driven west inside the corridor without turning east (pauses allowed)."""
    best = run = 0.0
    for k in range(1, len(x)):
        dx = x[k] - x[k - 1]
        inside = 11.0 < y[k] < 14.0
        if inside and dx < 0:
            run -= dx
        elif not (inside and dx < 0.002):
            run = 0.0
        best = max(best, run)
    return best


def analyse(folder: Path) -> dict:
    out = {}
    for r in csv.DictReader(open(folder / "episodes.csv")):
        f = next((folder / "trajectories").glob(f"*_ep{r['episode']}.json"))
        t = np.asarray(json.loads(f.read_text())["trajectory"], dtype=float)
        i = int(np.argmax(t[:, 2] > CORRIDOR_REACHED))
        x, y = t[i:, 1], t[i:, 2]
        below = y < ROOMS_BELOW
        o = out.setdefault("success" if r["success"] == "1" else r["reason"],
                           {"episodes": 0, "rooms_below": 0, "start_room": 0, "middle_room": 0, "back_west_3m": 0})
        o["episodes"] += 1
        o["rooms_below"] += int(i > 0 and below.any())
        o["start_room"] += int(i > 0 and (below & (x < 5.5)).any())
        o["middle_room"] += int(i > 0 and (below & (x >= 5.5) & (x < 11.0)).any())
        o["back_west_3m"] += int(longest_westward_run(t[:, 1], t[:, 2]) >= BACK_WEST_M)
    return out


if __name__ == "__main__":
    for arg in sys.argv[1:]:
        result = analyse(Path(arg))
        total = {k: sum(o[k] for o in result.values()) for k in next(iter(result.values()))}
        print(arg)
        for outcome, o in sorted(result.items()) + [("all", total)]:
            print(f"  {outcome:>8}: " + ", ".join(f"{k} {v}" for k, v in o.items()))
