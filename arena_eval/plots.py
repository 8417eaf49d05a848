"""Plots of a results directory, as the paper's figures, into DIR/plots/*.png.

    python -m arena_eval.plots DIR

- ``metrics_<map>.png`` (paper Fig. 5/6 a-c): success, collisions, time and path over the
  obstacle count, one colour per planner, opacity per obstacle speed (high opacity = low
  speed, as in the paper).
- ``speeds_<map>.png`` (Fig. 5/6 d-e): collisions and time over the obstacle speed, summed
  (collisions) or averaged (time, over successful episodes) over the obstacle counts.
- ``relative_<map>.png`` (Fig. 5/6 f): each planner's performance relative to the ARENA
  (``drl``) planner over the obstacle speed, when drl is among the planners (see ``relative``).
- ``trajectories_<map>_o<N>_v<speed>.png`` (Fig. 4): every episode's trajectory per
  planner over the map, collisions as circles of the robot radius, start and goal marked.
- ``fig4_v<speed>.png`` (Fig. 4 as the paper has it): the six scenarios (office and empty x
  5/10/20 obstacles) at the highest speed in one figure, the obstacles' segments as arrows.
Time and path are means over successful episodes, collisions totals, as in summary.csv.
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from arena_eval import cli
from arena_eval.results import (EPISODES_CSV, SUMMARY_CSV, TRAJECTORIES, CellKey, merged_summaries, parse_row,
                                read_episodes, read_summary)
from arena_eval.tables import totals
from arena_sim.errors import ArenaError

COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:gray")
METRICS = (("success_pct", "Success [%]"), ("collisions", "Collisions"), ("time_s", "Time [s]"),
           ("path_m", "Path [m]"))


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _alphas(values: list) -> dict:
    """Opacity per value: the first (lowest speed) opaque, the last faint."""
    if len(values) == 1:
        return {values[0]: 1.0}
    return {v: 1.0 - 0.7 * i / (len(values) - 1) for i, v in enumerate(values)}


def _safe(text: str) -> str:
    return "".join(c if c.isalnum() or c in ".-" else "-" for c in text)


def _map_label(map_: str) -> str:
    p = Path(map_)
    return (p.parent.name if p.name == "map.yaml" else p.stem) if map_.endswith((".yaml", ".yml")) else map_


def _label_axes(axes, xticks, xlabel: str, ylabels) -> None:
    """The metric panels' common look: ticks at the grid's values, labels, a light grid."""
    for ax, ylabel in zip(axes, ylabels):
        ax.set_xticks(xticks)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)


def _save(fig, path: Path) -> Path:
    """Lay out, write as a 110 dpi PNG and close (pyplot keeps open figures alive)."""
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    _plt().close(fig)
    return path


def plot_metrics(summary: list[dict], out_dir: Path) -> list[Path]:
    """Fig. 5/6 (a)-(c), (d)-(e): metrics over obstacle count and over obstacle speed, per map."""
    plt = _plt()
    files = []
    for map_ in dict.fromkeys(s["map"] for s in summary):
        cells = [s for s in summary if s["map"] == map_]
        planners = list(dict.fromkeys(s["planner"] for s in cells))
        speeds = sorted({s["speed"] for s in cells})
        alpha = _alphas(speeds)
        fig, axes = plt.subplots(1, 4, figsize=(16, 3.6))
        for pi, planner in enumerate(planners):
            for v in speeds:
                pts = sorted((s["obstacles"], s) for s in cells if s["planner"] == planner and s["speed"] == v)
                xs = [n for n, _ in pts]
                for ax, (key, label) in zip(axes, METRICS):
                    ax.plot(xs, [s[key] for _, s in pts], marker="o", color=COLORS[pi % len(COLORS)],
                            alpha=alpha[v], label=f"{planner}, {v:g} m/s")
        _label_axes(axes, sorted({s["obstacles"] for s in cells}), "dynamic obstacles", [lb for _, lb in METRICS])
        axes[0].set_ylim(-2, 102)
        axes[-1].legend(fontsize=7, loc="best")
        fig.suptitle(f"{_map_label(map_)}: metrics over obstacle count (opacity: obstacle speed)")
        files.append(_save(fig, out_dir / f"metrics_{_safe(_map_label(map_))}.png"))

        fig, axes = plt.subplots(1, 2, figsize=(9, 3.6))
        for pi, planner in enumerate(planners):
            coll, times = [], []
            for v in speeds:
                cs = [s for s in cells if s["planner"] == planner and s["speed"] == v]
                coll.append(sum(s["collisions"] for s in cs))
                # Mean over successful episodes of all obstacle counts, weighted by their number.
                w = [s["episodes"] * s["success_pct"] / 100 for s in cs if not math.isnan(s["time_s"])]
                t = [s["time_s"] for s in cs if not math.isnan(s["time_s"])]
                times.append(float(np.average(t, weights=w)) if w and sum(w) > 0 else math.nan)
            color = COLORS[pi % len(COLORS)]
            axes[0].plot(speeds, coll, marker="o", color=color, label=planner)
            axes[1].plot(speeds, times, marker="o", color=color, label=planner)
        _label_axes(axes, speeds, "obstacle speed [m/s]",
                    ["Collisions (all obstacle counts)", "Time [s] (lower is better)"])
        axes[1].legend(fontsize=8)
        fig.suptitle(f"{_map_label(map_)}: metrics over obstacle speed")
        files.append(_save(fig, out_dir / f"speeds_{_safe(_map_label(map_))}.png"))
    return files


def relative(summary: list[dict], planner: str, reference: str, map_: str, speed: float) -> float:
    """The paper's Fig. 5/6 (f): a planner's performance relative to ``reference`` [%].

    Over the cells of one map and speed: success (robustness) as planner / reference, time to
    goal (efficiency) and collisions (safety) as reference / planner, so that above 100 % is
    better than the reference in each; the three are averaged (the paper adds them; the mean
    keeps the reference at 100 %). Collisions count +1 on both sides (a planner without one)."""
    def agg(p):
        o = totals([s for s in summary if s["planner"] == p and s["map"] == map_ and s["speed"] == speed])
        return o["success_pct"], o["time_s"], o["collisions"]
    s_p, t_p, c_p = agg(planner)
    s_r, t_r, c_r = agg(reference)
    parts = [s_p / s_r if s_r else math.nan, t_r / t_p if t_p else math.nan, (c_r + 1) / (c_p + 1)]
    return 100 * float(np.mean(parts))


def plot_relative(summary: list[dict], out_dir: Path, reference: str = "drl") -> list[Path]:
    """Fig. 5/6 (f) per map; nothing when the reference planner is not in the results."""
    if reference not in {s["planner"] for s in summary}:
        return []
    plt = _plt()
    files = []
    for map_ in dict.fromkeys(s["map"] for s in summary):
        cells = [s for s in summary if s["map"] == map_]
        planners = list(dict.fromkeys(s["planner"] for s in cells))
        speeds = sorted({s["speed"] for s in cells})
        fig, ax = plt.subplots(figsize=(5, 3.6))
        for pi, planner in enumerate(planners):
            ax.plot(speeds, [relative(cells, planner, reference, map_, v) for v in speeds], marker="o",
                    color=COLORS[pi % len(COLORS)], label=planner)
        _label_axes([ax], speeds, "obstacle speed [m/s]", [f"performance relative to {reference} [%]"])
        ax.legend(fontsize=8)
        ax.set_title(f"{_map_label(map_)}: mean of success, time and collision ratios")
        files.append(_save(fig, out_dir / f"relative_{_safe(_map_label(map_))}.png"))
    return files


def _load_world(map_: str):
    from arena_sim.world import World
    try:
        return World.from_name_or_path(map_)
    except ArenaError as e:
        print(f"warning: {e}; drawing trajectories without the map", file=sys.stderr)
        return None


def plot_trajectories(rows: list[dict], traj_dir: Path | list[Path], out_dir: Path,
                      robot_radius: float | None = None) -> list[Path]:
    """Fig. 4: per scenario (map, obstacles, speed) every planner's trajectories and collisions.

    ``traj_dir``: the trajectories folder, or several (results merged from several runs)."""
    traj_dirs = [Path(traj_dir)] if isinstance(traj_dir, (str, Path)) else [Path(d) for d in traj_dir]
    plt = _plt()
    from matplotlib.patches import Circle
    if robot_radius is None:
        from arena_sim.types import RobotParams
        robot_radius = RobotParams.load().radius
    files = []
    scenarios = list(dict.fromkeys((r["map"], r["obstacles"], r["speed"]) for r in rows))
    worlds = {}
    for map_, n, v in scenarios:
        if map_ not in worlds:
            worlds[map_] = _load_world(map_)
        world = worlds[map_]
        cell_rows = [r for r in rows if (r["map"], r["obstacles"], r["speed"]) == (map_, n, v)]
        planners = list(dict.fromkeys(r["planner"] for r in cell_rows))
        aspect = world.height_m / world.width_m if world is not None else 1.0
        fig, ax = plt.subplots(figsize=(7, min(12.0, max(3.0, 6.2 * aspect + 0.8))))
        if world is not None:
            x0, y0 = world.origin
            ax.imshow(world.occupied, origin="lower", cmap="Greys", vmin=0, vmax=1.6, interpolation="nearest",
                      extent=(x0, x0 + world.width_m, y0, y0 + world.height_m))
        alpha = max(0.08, min(0.8, 3.0 / max(1, len(cell_rows) / max(1, len(planners)))))
        for pi, planner in enumerate(planners):
            color = COLORS[pi % len(COLORS)]
            labelled = False
            for r in (r for r in cell_rows if r["planner"] == planner):
                key = CellKey(r["planner"], r["map"], r["obstacles"], r["speed"], r["seed"])
                name = f"{key.slug}_ep{r['episode']}.json"
                f = next((d / name for d in traj_dirs if (d / name).is_file()), None)
                if f is None:
                    continue
                doc = json.loads(f.read_text(encoding="utf-8"))
                traj = np.asarray(doc["trajectory"], dtype=float).reshape(-1, 4)
                ax.plot(traj[:, 1], traj[:, 2], color=color, alpha=alpha, lw=1.0,
                        label=None if labelled else planner)
                labelled = True
                for cx, cy in np.asarray(doc["collision_positions"], dtype=float).reshape(-1, 2):
                    ax.add_patch(Circle((cx, cy), robot_radius, fill=False, ec=color, alpha=min(1.0, 2 * alpha)))
                if doc.get("start"):
                    ax.plot(*doc["start"][:2], marker="o", color="black", ms=4)
                if doc.get("goal"):
                    ax.plot(*doc["goal"][:2], marker="*", color="gold", mec="black", ms=10)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.legend(loc="upper right", fontsize=8)
        ax.set_title(f"{_map_label(map_)}, {n} obstacles at {v:g} m/s (circles: collisions)")
        files.append(_save(fig, out_dir / f"trajectories_{_safe(_map_label(map_))}_o{n}_v{v:g}.png"))
    return files


def _trajectory(traj_dirs: list[Path], r: dict) -> dict | None:
    key = CellKey(r["planner"], r["map"], r["obstacles"], r["speed"], r["seed"])
    name = f"{key.slug}_ep{r['episode']}.json"
    f = next((d / name for d in traj_dirs if (d / name).is_file()), None)
    return json.loads(f.read_text(encoding="utf-8")) if f is not None else None


def plot_fig4(rows: list[dict], traj_dirs: list[Path], out_dir: Path, robot_radius: float | None = None,
              episodes_per_planner: int = 10) -> list[Path]:
    """The paper's Fig. 4: one panel per scenario (map x obstacle count) at the highest speed,
    the first ``episodes_per_planner`` trajectories of each planner, collisions as circles and
    each obstacle's segment as an arrow from its start to its end (the scenario file's)."""
    if not rows:
        return []
    plt = _plt()
    from matplotlib.patches import Circle
    from arena_sim.scenario import resolve_scenario
    if robot_radius is None:
        from arena_sim.types import RobotParams
        robot_radius = RobotParams.load().radius
    speed = max(r["speed"] for r in rows)
    panels = sorted({(r["map"], r["obstacles"]) for r in rows if r["speed"] == speed},
                    key=lambda k: (k[0] != "office", k[0], k[1]))
    maps = list(dict.fromkeys(m for m, _ in panels))
    counts = sorted({n for _, n in panels})
    fig, axes = plt.subplots(len(maps), len(counts), figsize=(4.2 * len(counts), 4.2 * len(maps)), squeeze=False)
    planners = list(dict.fromkeys(r["planner"] for r in rows))
    for ax in axes.ravel():
        ax.set_axis_off()
    for mi, map_ in enumerate(maps):
        for ci, n in enumerate(counts):
            if (map_, n) not in panels:
                continue
            ax = axes[mi, ci]
            ax.set_axis_on()
            try:
                world, sc = resolve_scenario(map_, obstacles=n, speed=speed)
            except ArenaError:
                world, sc = _load_world(map_), None
            if world is not None:
                x0, y0 = world.origin
                ax.imshow(world.occupied, origin="lower", cmap="Greys", vmin=0, vmax=1.6, interpolation="nearest",
                          extent=(x0, x0 + world.width_m, y0, y0 + world.height_m))
            for g in (sc.obstacles if sc is not None else ()):
                if g.motion == "waypoints" and len(g.waypoints) >= 2:
                    (ax_, ay_), (bx_, by_) = g.waypoints[0], g.waypoints[-1]
                    ax.annotate("", xy=(bx_, by_), xytext=(ax_, ay_),
                                arrowprops=dict(arrowstyle="->", color="dimgray", lw=0.8))
            for pi, planner in enumerate(planners):
                color = COLORS[pi % len(COLORS)]
                cell = [r for r in rows if (r["planner"], r["map"], r["obstacles"], r["speed"]) == (planner, map_, n, speed)]
                for k, r in enumerate(cell[:episodes_per_planner]):
                    doc = _trajectory(traj_dirs, r)
                    if doc is None:
                        continue
                    traj = np.asarray(doc["trajectory"], dtype=float).reshape(-1, 4)
                    ax.plot(traj[:, 1], traj[:, 2], color=color, alpha=0.5, lw=0.9, label=planner if k == 0 else None)
                    for cx, cy in np.asarray(doc["collision_positions"], dtype=float).reshape(-1, 2):
                        ax.add_patch(Circle((cx, cy), robot_radius, fill=False, ec=color, alpha=0.6))
            if sc is not None and not isinstance(sc.start, str):
                ax.plot(*sc.start[:2], marker="o", color="black", ms=4)
            if sc is not None and not isinstance(sc.goal, str):
                ax.plot(*sc.goal[:2], marker="*", color="gold", mec="black", ms=10)
            ax.set_aspect("equal")
            ax.set_title(f"{_map_label(map_)}, {n} obstacles, {speed:g} m/s", fontsize=9)
            ax.tick_params(labelsize=7)
    handles, labels = [], []
    for ax in axes.ravel():
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    if handles:
        fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=9)
    fig.suptitle("Trajectories (circles: collisions; arrows: obstacle segments)")
    fig.tight_layout(rect=(0, 0.04, 1, 0.97))
    path = out_dir / f"fig4_v{speed:g}.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return [path]


def make_plots(results_dir: str | Path | list, out: str | Path | None = None) -> list[Path]:
    """Every plot of one results directory, or of several merged (e.g. one run per planner);
    PNGs into ``out`` (default: the first directory's plots/). Returns the PNG paths.
    Raises ArenaError without results or when two directories hold the same cell."""
    dirs = [Path(results_dir)] if isinstance(results_dir, (str, Path)) else [Path(d) for d in results_dir]
    for d in dirs:
        if not (d / EPISODES_CSV).is_file():
            raise ArenaError(f"{d}: no {EPISODES_CSV} (not a results directory)")
    summary = merged_summaries([read_summary(d / SUMMARY_CSV) for d in dirs], dirs)
    rows = [parse_row(r) for d in dirs for r in read_episodes(d / EPISODES_CSV)]
    out = Path(out) if out is not None else dirs[0] / "plots"
    out.mkdir(parents=True, exist_ok=True)
    traj_dirs = [d / TRAJECTORIES for d in dirs]
    return (plot_metrics(summary, out) + plot_relative(summary, out) + plot_trajectories(rows, traj_dirs, out)
            + plot_fig4(rows, traj_dirs, out))


def main(argv: list[str] | None = None) -> int:
    p = cli.Parser(prog="python -m arena_eval.plots", description="Plots of results directories into DIR/plots/.")
    p.add_argument("dir", type=Path, nargs="+",
                   help="results directory written by arena_eval.run or arena_eval.suite (several: merged)")
    p.add_argument("--out", type=Path, help="folder for the PNGs (default: the first directory's plots/)")
    args = p.parse_args(argv)
    try:
        files = make_plots(args.dir, args.out)
    except ArenaError as e:
        return cli.fail(str(e))
    for f in files:
        print(f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
