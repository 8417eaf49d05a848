"""Headless runner: one cell's episodes, the same cores as the ROS graph, in one process.

    python -m arena_eval.run --map office --planner dwa --obstacles 10 --speed 0.2 \
        --episodes 20 --seed 1 [--scenario FILE] [--out DIR] [--resume] \
        [--waypoint-mode spatial_horizon|subsample] [--cell-index K] [--planner-param KEY=VALUE] \
        [--global-planner-param KEY=VALUE] [--waypoint-param KEY=VALUE]
        [--record [--record-topics T1,T2] | --record-episodes K1,K2]

``--map`` is a shipped map's name or the path of any map_server YAML (start and goal are
then drawn from free space). With ``--out DIR`` it writes DIR/episodes.csv,
DIR/summary.csv and DIR/trajectories/ (arena_eval.results); ``--resume`` skips the
episodes already there. ``--cell-index`` selects the seeds of that cell of a suite grid
(arena_sim.seeds), so one suite cell can be rerun alone. ``--planner-param`` overrides a key of
the planner's parameter file (``--planner drl --planner-param model_path=runs/NAME/model.pt``
evaluates a model of your own); ``--global-planner-param`` and ``--waypoint-param`` do the same for
params/global_planner.yaml and params/waypoint.yaml (``--global-planner-param obstacle_layer=false``,
``--waypoint-param d_ahead=2.0``), so a what-if needs no edited parameter file; write such runs to
their own ``--out``. ``--record`` writes the topics the ROS graph would publish, through the codec
and at the same sim stamps, as a rosbag2 (MCAP) under DIR/bags/ (``arena_eval.recording``).
Exit codes: 0 done, 2 bad input (one line on stderr), 130 interrupted (finished episodes stay
written).
"""
from __future__ import annotations

import sys

from arena_eval import cli
from arena_eval.cell import WAYPOINT_MODES, CellRunner, CellSpec
from arena_eval.metrics import aggregate
from arena_eval.results import ResultsWriter, episode_row, parse_row
from arena_eval.tables import long_table
from arena_sim.errors import ArenaError, ConfigError
from arena_sim.params import parse_param_overrides
from arena_sim.scenario import default_cell


def build_parser() -> cli.Parser:
    p = cli.Parser(prog="python -m arena_eval.run", description=__doc__.split("\n\n")[0])
    cli.add_episode_options(p, required=True, planner_help="local planner name (dwa, mpc, teb, drl, ...)",
                            out_help="results directory (episodes.csv, summary.csv, trajectories/)")
    p.add_argument("--waypoint-mode", choices=WAYPOINT_MODES, help="intermediate planner mode (default: params/waypoint.yaml)")
    p.add_argument("--global-planner-param", action="append", default=[], metavar="KEY=VALUE",
                   help="override one key of params/global_planner.yaml (repeatable), e.g. obstacle_layer=false")
    p.add_argument("--waypoint-param", action="append", default=[], metavar="KEY=VALUE",
                   help="override one key of params/waypoint.yaml (repeatable), e.g. d_ahead=2.0")
    p.add_argument("--record-episodes", metavar="K1,K2",
                   help="record only these episodes, one bag each (OUT/bags/<cell>_ep<K>; implies --record)")
    return p


def check_counts(**values) -> None:
    """Non-negative integers/floats for counts and speeds; ConfigError otherwise."""
    for name, (value, lo) in values.items():
        if value < lo:
            raise ConfigError(f"--{name.replace('_', '-')} = {value} must be >= {lo}")


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.resume and args.out is None:
        return cli.fail("--resume needs --out DIR (the run to continue)")
    recording_asked = bool(args.record or args.record_episodes)
    if recording_asked and args.out is None:
        return cli.fail("--record writes its bags under --out DIR/bags/: give --out")
    try:
        topics = cli.record_topics(args, recording_asked)
    except ArenaError as e:
        return cli.fail(str(e))
    args.obstacles, args.speed = default_cell(args.scenario, args.obstacles, args.speed)
    writer = recording = None
    try:
        check_counts(episodes=(args.episodes, 1), seed=(args.seed, 0), cell_index=(args.cell_index, 0),
                     obstacles=(args.obstacles if args.obstacles is not None else 0, 0),
                     speed=(args.speed if args.speed is not None else 0.0, 0.0))
        spec = CellSpec(planner=args.planner, map=args.map, obstacles=args.obstacles, speed=args.speed,
                        seed=args.seed, cell_index=args.cell_index, scenario=args.scenario,
                        waypoint_mode=args.waypoint_mode, planner_params=parse_param_overrides(args.planner_param),
                        global_planner_params=parse_param_overrides(
                            args.global_planner_param, "--global-planner-param", "params/global_planner.yaml"),
                        waypoint_params=parse_param_overrides(args.waypoint_param, "--waypoint-param",
                                                              "params/waypoint.yaml"))
        runner = CellRunner(spec)
        key = runner.key
        if args.out is not None:
            writer = ResultsWriter(args.out, [key], resume=args.resume)
        todo = [k for k in range(args.episodes) if writer is None or not writer.done(key, k)]
        if recording_asked:
            from arena_eval.recording import HeadlessRecording, parse_episodes
            picked = parse_episodes(args.record_episodes, args.episodes) if args.record_episodes else None
            recording = HeadlessRecording(args.out, key.slug, runner.sim.world, topics, picked)
        rows = []
        with cli.progress(args.episodes, args.episodes - len(todo), key.slug) as bar:
            successes = 0
            for k in todo:
                rec = runner.run(k, recording)
                if writer is not None:
                    writer.write(key, rec)
                rows.append(parse_row(episode_row(key, rec)))
                successes += rec.success
                bar.set_postfix(success=f"{successes}/{len(rows)}", refresh=False)
                bar.update(1)
        summaries = writer.finish() if writer is not None else aggregate(rows)
        if recording is not None:
            recording.finish(len(todo), runner.sim.stamp)
    except (ArenaError, KeyboardInterrupt, SystemError) as e:  # SystemError: a Ctrl-C in a compiled call
        return cli.stopped(e, args.out, writer)
    finally:
        if recording is not None:
            recording.close()
    print(long_table(summaries))
    if args.out is not None:
        print(f"results in {args.out}/ (episodes.csv, summary.csv, trajectories/)")
    if recording is not None and recording.paths:
        print(f"bags: {', '.join(str(p) for p in recording.paths)}")
    return 0


if __name__ == "__main__":
    cli.stop_on_sigterm()
    sys.exit(main())
