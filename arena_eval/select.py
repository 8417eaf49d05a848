"""Choose among DRL model files (training snapshots): each on the same headless cell and seeds.

    python -m arena_eval.select runs/NAME/snapshots/*.pt --map office --obstacles 10 \
        --speed 0.2 --episodes 40 --seed 1 --seed 2 --cell-index 4 --out runs/NAME/select.csv

``--planner cadrl`` chooses among CADRL models the same way (default ``drl``, ARENA).

A policy's success can move by tens of points between checkpoints a few hundred updates apart,
and the best of many checkpoints on one seed is mostly luck: so every model runs on every
``--seed`` (suite seeds; with ``--cell-index`` the episodes are those of that suite cell), and
the ranking is by the mean over the seeds. One CSV row per model and seed is appended as soon as
it is done; a rerun with the same ``--out`` skips the rows already there (Ctrl-C loses at most
the model-seed pair in progress).
"""
from __future__ import annotations

import csv
import statistics
import sys
from pathlib import Path

from arena_eval import cli
from arena_sim.errors import ArenaError, ConfigError, is_interrupt

COLUMNS = ("model", "map", "obstacles", "speed", "seed", "cell_index", "episodes", "success_pct", "goals",
           "timeouts", "collisions", "time_s")


PLANNERS = ("drl", "cadrl")  # the learned planners, whose model files this chooses among


def evaluate(model: str, map_: str, obstacles: int, speed: float, seed: int, cell_index: int,
             episodes: int, bar=None, planner: str = "drl") -> dict:
    """One row: the model on ``episodes`` episodes of one cell (headless, as arena_eval.run)."""
    from arena_eval.cell import CellRunner, CellSpec

    runner = CellRunner(CellSpec(planner, map_, obstacles, speed, seed, cell_index, wire="none",
                                 planner_params=(("model_path", model),)))
    recs = []
    for k in range(episodes):
        recs.append(runner.run(k))
        if bar is not None:
            bar.update(1)
    goals = [r.time_s for r in recs if r.reason == "goal"]
    return {"model": model, "map": map_, "obstacles": obstacles, "speed": speed, "seed": seed,
            "cell_index": cell_index, "episodes": episodes,
            "success_pct": round(100.0 * sum(r.success for r in recs) / episodes, 1), "goals": len(goals),
            "timeouts": sum(r.reason == "timeout" for r in recs), "collisions": sum(r.collisions for r in recs),
            "time_s": round(statistics.mean(goals), 1) if goals else ""}


def _key(r: dict) -> tuple:
    """What identifies a row's run: model, cell, seed and episode count."""
    return (r["model"], r["map"], int(r["obstacles"]), float(r["speed"]), int(r["seed"]), int(r["cell_index"]),
            int(r["episodes"]))


def read_rows(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    with open(path, newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        if reader.fieldnames is None:
            return []
        if tuple(reader.fieldnames) != COLUMNS:
            raise ConfigError(f"{path}: not a selection CSV of this tool (columns {', '.join(COLUMNS)})")
        return list(reader)


def ranking(rows: list[dict]) -> str:
    """Markdown table: one line per model, best mean success over the seeds first."""
    seeds = sorted({int(r["seed"]) for r in rows})
    by_model: dict[str, dict[int, dict]] = {}
    for r in rows:
        by_model.setdefault(r["model"], {})[int(r["seed"])] = r
    lines = ["| model | " + " | ".join(f"seed {s} [%]" for s in seeds) + " | mean [%] | collisions | timeouts |",
             "|:---|" + "---:|" * (len(seeds) + 3)]
    scored = []
    for model, per_seed in by_model.items():
        mean = statistics.mean(float(r["success_pct"]) for r in per_seed.values())
        scored.append((-mean, model, per_seed, mean))
    for _, model, per_seed, mean in sorted(scored):
        cells = [per_seed[s]["success_pct"] if s in per_seed else "-" for s in seeds]
        lines.append(f"| {model} | " + " | ".join(cells) + f" | {mean:.1f} | "
                     f"{sum(int(r['collisions']) for r in per_seed.values())} | "
                     f"{sum(int(r['timeouts']) for r in per_seed.values())} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = cli.Parser(prog="python -m arena_eval.select", description=__doc__.splitlines()[0])
    p.add_argument("models", nargs="+", help="model files (model.pt, snapshots/model_*.pt, checkpoints)")
    p.add_argument("--planner", choices=PLANNERS, default="drl", help="the learned planner the models are of (default drl)")
    p.add_argument("--map", default="office", help="shipped map name or map_server YAML (default office)")
    p.add_argument("--obstacles", type=int, default=10)
    p.add_argument("--speed", type=float, default=0.2, help="obstacle speed [m/s]")
    p.add_argument("--episodes", type=int, default=40, help="episodes per model and seed")
    p.add_argument("--seed", type=int, action="append", help="suite seed (repeatable; default 1 and 2)")
    p.add_argument("--cell-index", type=int, default=0, help="the cell's index in its suite grid (episode seeds)")
    p.add_argument("--out", type=Path, required=True, help="CSV of results (appended; a rerun skips rows in it)")
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    seeds = list(dict.fromkeys(args.seed or [1, 2]))
    args.models = list(dict.fromkeys(args.models))  # a model named twice (shell globs overlap) runs once
    if args.episodes < 1:
        return cli.fail("--episodes must be >= 1")
    cli.stop_on_sigterm()

    def run_key(model: str, seed: int) -> tuple:
        return _key({"model": model, "map": args.map, "obstacles": args.obstacles, "speed": args.speed, "seed": seed,
                     "cell_index": args.cell_index, "episodes": args.episodes})
    try:
        from arena_planners.drl.network import MODEL_FORMAT, load_model
        fmt = MODEL_FORMAT
        if args.planner == "cadrl":
            from arena_planners.cadrl.network import CADRL_FORMAT as fmt
        for m in args.models:
            load_model(m, expect=fmt)  # every file is a loadable model of the planner before anything runs
        rows = read_rows(args.out)
        done = {_key(r) for r in rows}
        todo = [(m, s) for m in args.models for s in seeds if run_key(m, s) not in done]
        args.out.parent.mkdir(parents=True, exist_ok=True)
        new_file = not args.out.is_file() or args.out.stat().st_size == 0
        bar = None if args.no_progress else cli.progress(len(todo) * args.episodes, 0, "select")
        with open(args.out, "a", newline="", encoding="utf-8") as f:
            w = csv.DictWriter(f, fieldnames=COLUMNS)
            if new_file:
                w.writeheader()
            for m, s in todo:
                row = evaluate(m, args.map, args.obstacles, args.speed, s, args.cell_index, args.episodes, bar,
                               args.planner)
                w.writerow(row)
                f.flush()
                rows.append({k: str(v) for k, v in row.items()})
        if bar is not None:
            bar.close()
    except ArenaError as e:
        return cli.fail(str(e))
    except (KeyboardInterrupt, SystemError) as e:  # SystemError: a Ctrl-C inside a compiled call
        if not is_interrupt(e):
            raise
        print(f"\ninterrupted: finished rows are in {args.out}; rerun the same command to continue", file=sys.stderr)
        return cli.EXIT_INTERRUPTED
    asked = {run_key(m, s) for m in args.models for s in seeds}
    wanted = [r for r in rows if _key(r) in asked]
    print(ranking(wanted))
    return 0


if __name__ == "__main__":
    sys.exit(main())
