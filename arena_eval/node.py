"""The evaluator node ``evaluator``: /arena/events -> the results directory, as headless mode writes it.

    python -m arena_eval.node --ros-args --params-file params/evaluator.yaml \
        -p out_dir:=results/run1 -p planner:=dwa -p map:=office -p obstacles:=10 -p speed:=0.2 -p seed:=1

Subscribes /arena/events (reliable, keep_all, transient_local: a late start still gets every
event) and feeds each one to ``arena_eval.metrics.EpisodeCollector``; a malformed event is
logged and skipped. Each finished episode becomes one row of DIR/episodes.csv (fsync'ed per
episode, so an interrupted run keeps every finished episode) and one trajectory file
(DIR/trajectories/), through ``arena_eval.results.ResultsWriter``, the writer headless mode
uses. On ``suite_end`` it rewrites episodes.csv in order, writes DIR/summary.csv and
publishes the summary as JSON on /arena/summary (std_msgs/String, latched).

Parameters (``EvaluatorParams``, params/evaluator.yaml): out_dir, resume (continue a run
in out_dir, skipping its finished episodes), and the cell the rows are filed under: planner,
map, obstacles, speed, seed (as the launcher ran them).
"""
from __future__ import annotations

import json
import math
import sys
from dataclasses import asdict, dataclass

from rclpy.node import Node
from std_msgs.msg import String

from arena_eval.metrics import EpisodeCollector
from arena_eval.results import CellKey, ResultsWriter
from arena_eval.tables import long_table
from arena_sim import codec
from arena_sim.node_toolkit import core_parameters, core_source, errors_named, node_params_file, run_node
from arena_sim.params import PARAMS_DIR, load_params, param

NODE_NAME = "evaluator"
PARAMS_FILE = PARAMS_DIR / "evaluator.yaml"
SUMMARY_TOPIC = "/arena/summary"
SUMMARY_SCHEMA = "arena.summary/1"


@dataclass(frozen=True)
class EvaluatorParams:
    out_dir: str = param("results", help="results directory (episodes.csv, summary.csv, trajectories/)")
    resume: bool = param(False, help="continue the run in out_dir, skipping finished episodes")
    planner: str = param("dwa", help="local planner name the rows are filed under")
    map: str = param("office", help="shipped map name or map YAML path, as given to the launcher")
    obstacles: int = param(10, 0, 100000, help="number of dynamic obstacles of the cell")
    speed: float = param(0.2, 0.0, 100.0, help="obstacle speed of the cell [m/s]")
    seed: int = param(1, 0, None, help="suite seed")

    def __post_init__(self):
        if not self.out_dir:
            raise ValueError("key 'out_dir' must name a directory")


class _RosLog:
    """The logging.Logger calls EpisodeCollector makes, forwarded to the node's logger."""

    def __init__(self, logger):
        self._log = logger

    def error(self, fmt, *args):
        self._log.error(fmt % args if args else fmt)

    def warning(self, fmt, *args):
        self._log.warn(fmt % args if args else fmt)

    def info(self, fmt, *args):
        self._log.info(fmt % args if args else fmt)


def _no_nan(x):
    return None if isinstance(x, float) and math.isnan(x) else x


def read_parameters(node, cli_args=None) -> EvaluatorParams:
    """The evaluator's parameters, validated; ``node`` is the node or a ``FileParameters``
    (bringup checks the files before any node starts)."""
    path = node_params_file(NODE_NAME, PARAMS_FILE, cli_args)
    overrides = core_parameters(node, ())
    with errors_named(path, core_source(path, NODE_NAME, overrides)):
        return load_params(EvaluatorParams, path, NODE_NAME, overrides)


class EvaluatorNode(Node):
    """See the module docstring. ``written`` counts rows written by this node, ``skipped`` the
    episodes that were already in out_dir (resume) or arrived twice."""

    def __init__(self, **node_kwargs):
        node_kwargs.setdefault("automatically_declare_parameters_from_overrides", True)
        super().__init__(NODE_NAME, **node_kwargs)
        self.params = read_parameters(self, node_kwargs.get("cli_args"))
        p = self.params
        self.key = CellKey(p.planner, p.map, p.obstacles, p.speed, p.seed)
        self.writer = ResultsWriter(p.out_dir, [self.key], resume=p.resume)
        self.collector = EpisodeCollector(logger=_RosLog(self.get_logger()))
        self.written = self.skipped = self.stalled = 0
        self.summary: dict | None = None
        self._summary_pub = self.create_publisher(String, SUMMARY_TOPIC, codec.QOS_LATCHED)
        self.create_subscription(codec.TOPICS["/arena/events"].msg_type, "/arena/events", self._on_event,
                                 codec.qos_for("/arena/events"))
        self.get_logger().info(f"writing {self.key.slug} to {p.out_dir}/ "
                               f"({self.writer.finished} finished episode(s) there)")

    @property
    def malformed(self) -> int:
        return self.collector.errors

    def _on_event(self, msg) -> None:
        seen_end = self.collector.suite_end
        rec = self.collector.feed(msg.data)
        if rec is not None and rec.reason == "stalled":
            # The graph's fault (a node stopped answering), not the planner's: not an outcome.
            # It stays in the log and the events; without a row, --resume runs it again.
            self.stalled += 1
            self.get_logger().warning(f"episode {rec.episode} stalled: not written to {self.params.out_dir}/ "
                                      f"(a stall is no result; rerun with --resume to run it again)")
        elif rec is not None:
            if self.writer.done(self.key, rec.episode):
                self.skipped += 1
                self.get_logger().info(f"episode {rec.episode} is already in {self.params.out_dir}: skipped")
            else:
                if self.summary is not None:  # more episodes after a suite_end: reopen the run
                    self.writer = ResultsWriter(self.params.out_dir, [self.key], resume=True)
                    self.summary = None
                self.writer.write(self.key, rec)
                self.written += 1
                self.get_logger().info(f"episode {rec.episode}: {rec.reason}, success={rec.success}, "
                                       f"time {rec.time_s:.2f} s, path {rec.path_m:.2f} m, "
                                       f"collisions {rec.collisions}, replans {rec.replans}")
        if self.collector.suite_end is not None and self.collector.suite_end is not seen_end:
            self._finish()

    def _finish(self) -> None:
        if self.summary is not None:
            return
        summaries = self.writer.finish()
        self.summary = {
            "schema": SUMMARY_SCHEMA, "out_dir": self.params.out_dir,
            "episodes": sum(s.episodes for s in summaries), "malformed_events": self.collector.errors,
            "cells": [{k: _no_nan(v) for k, v in asdict(s).items()} for s in summaries]}
        self._summary_pub.publish(String(data=json.dumps(self.summary, separators=(",", ":"))))
        self.get_logger().info("suite finished:\n" + long_table(summaries))

    def destroy_node(self):
        self.writer.close()
        return super().destroy_node()


def main(argv: list[str] | None = None) -> int:
    return run_node(EvaluatorNode, argv)


if __name__ == "__main__":
    sys.exit(main())
