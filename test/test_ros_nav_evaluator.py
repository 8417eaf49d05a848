"""The evaluator node over DDS: rows from scripted events, malformed events skipped, summary, resume."""
from __future__ import annotations

import json

import pytest

pytest.importorskip("rclpy")

from rclpy.parameter import Parameter  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from arena_eval.node import SUMMARY_TOPIC, EvaluatorNode  # noqa: E402
from arena_eval.results import read_episodes, read_summary  # noqa: E402
from arena_sim import codec  # noqa: E402
from arena_sim.errors import ArenaError, ConfigError  # noqa: E402
from ros_nav_harness import Probe, RosHarness, wait_for  # noqa: E402

S = codec.EVENT_SCHEMA


@pytest.fixture(autouse=True)
def _ros_log(tmp_path, monkeypatch):
    monkeypatch.setenv("ROS_LOG_DIR", str(tmp_path / "ros_log"))


def start(k, stamp):
    return {"schema": S, "type": "episode_start", "episode": k, "scenario": "obstacles_5", "seed": [1, 0, k],
            "start": [1.0, 1.0, 0.0], "goal": [9.0, 9.0], "stamp": stamp}


def end(k, stamp, reason="goal", time_s=31.2, path_m=12.3456, collisions=0):
    return {"schema": S, "type": "episode_end", "episode": k, "stamp": stamp, "reason": reason, "time_s": time_s,
            "path_m": path_m, "collisions": collisions,
            "trajectory": [[0.1 * i, 1.0 + 0.1 * i, 1.0, 0.0] for i in range(5)],
            "collision_positions": [[2.0, 1.0]] * collisions}


def params(out_dir, resume=False):
    return [Parameter("out_dir", value=str(out_dir)), Parameter("resume", value=resume),
            Parameter("planner", value="dwa"), Parameter("map", value="empty"), Parameter("obstacles", value=5),
            Parameter("speed", value=0.1), Parameter("seed", value=3)]


class Graph:
    def __init__(self, out_dir, resume=False):
        self.h = RosHarness()
        self.node = self.h.add(EvaluatorNode(context=self.h.context, parameter_overrides=params(out_dir, resume)))
        self.probe = self.h.add(Probe(self.h.context, listen=(SUMMARY_TOPIC,), extra_topics={
            SUMMARY_TOPIC: codec.Topic(SUMMARY_TOPIC, String, codec.QOS_LATCHED)}))
        self.h.start()
        self.probe.wait_matched(("/arena/events",))

    def send(self, *events):
        for ev in events:
            self.probe.pub("/arena/events", ev if isinstance(ev, String) else codec.encode_event(ev))

    def close(self):
        self.h.close()


@pytest.fixture
def graph_factory():
    graphs = []

    def make(out_dir, resume=False):
        g = Graph(out_dir, resume)
        graphs.append(g)
        return g
    yield make
    for g in graphs:
        g.close()


def test_rows_per_episode_malformed_skipped_and_summary_on_suite_end(tmp_path, graph_factory):
    out = tmp_path / "run"
    g = graph_factory(out)
    g.send(start(0, 0), {"schema": S, "type": "replan", "episode": 0, "stamp": 5, "reason": "stuck"},
           String(data="{not json"), String(data=json.dumps({"schema": S, "type": "episode_end", "episode": 0})),
           {"schema": S, "type": "replan", "episode": 0, "stamp": 7, "reason": "off_course"},
           end(0, 100, collisions=1))
    wait_for(lambda: g.node.written == 1, what="the first row")
    rows = read_episodes(out / "episodes.csv")  # flushed per episode, before the suite ends
    assert rows == [{"planner": "dwa", "map": "empty", "obstacles": "5", "speed": "0.1", "seed": "3",
                     "episode": "0", "reason": "goal", "success": "1", "time_s": "31.20", "path_m": "12.346",
                     "collisions": "1", "replans": "2"}]
    assert g.node.malformed == 2
    traj = json.loads((out / "trajectories" / "dwa_empty_o5_v0.1_s3_ep0.json").read_text())
    assert len(traj["trajectory"]) == 5 and traj["collision_positions"] == [[2.0, 1.0]]

    g.send(start(1, 200), end(1, 300, reason="timeout", time_s=180.0, collisions=3),
           {"schema": S, "type": "suite_end", "episodes": 2, "stamp": 300})
    wait_for(lambda: len(g.probe.received[SUMMARY_TOPIC]) == 1, what="the summary")
    summary = json.loads(g.probe.received[SUMMARY_TOPIC][0].data)
    assert summary["episodes"] == 2 and summary["malformed_events"] == 2
    (cell,) = summary["cells"]
    assert (cell["success_pct"], cell["collisions"], cell["time_s"]) == (50.0, 4, 31.2)
    (s,) = read_summary(out / "summary.csv")
    assert s["success_pct"] == 50.0 and s["episodes"] == 2
    assert [r["reason"] for r in read_episodes(out / "episodes.csv")] == ["goal", "timeout"]


def test_resume_skips_finished_episodes_and_without_resume_refuses(tmp_path, graph_factory):
    out = tmp_path / "run"
    g = graph_factory(out)
    g.send(start(0, 0), end(0, 100))
    wait_for(lambda: g.node.written == 1, what="episode 0")
    g.close()
    with pytest.raises(ArenaError, match="--resume"):
        h = RosHarness()
        try:
            EvaluatorNode(context=h.context, parameter_overrides=params(out, resume=False))
        finally:
            h.close()
    g2 = graph_factory(out, resume=True)
    g2.send(start(0, 0), end(0, 100), start(1, 200), end(1, 300),
            {"schema": S, "type": "suite_end", "episodes": 2, "stamp": 300})
    wait_for(lambda: g2.node.summary is not None, what="the summary")
    assert (g2.node.written, g2.node.skipped) == (1, 1)
    assert [r["episode"] for r in read_episodes(out / "episodes.csv")] == ["0", "1"]


@pytest.mark.parametrize("override, needle", [
    (Parameter("obstacles", value=-1), "obstacles"),
    (Parameter("out_dir", value=""), "out_dir"),
    (Parameter("bogus", value=1), "unknown key 'bogus'"),
])
def test_bad_parameters(tmp_path, override, needle):
    h = RosHarness()
    try:
        with pytest.raises(ConfigError, match=needle):
            EvaluatorNode(context=h.context, parameter_overrides=[Parameter("out_dir", value=str(tmp_path)), override])
    finally:
        h.close()


def test_a_stalled_episode_is_no_row_and_resume_runs_it_again(tmp_path, graph_factory):
    # Issue 17: a stall (a node stopped answering) was filed as a failed episode and --resume
    # skipped it, so the summary said 50 % where an uninterrupted run says 100 %.
    out = tmp_path / "run"
    g = graph_factory(out)
    g.send(start(0, 0), end(0, 100), start(1, 200), end(1, 260, reason="stalled", time_s=6.0))
    wait_for(lambda: g.node.stalled == 1, what="the stalled episode")
    assert [r["episode"] for r in read_episodes(out / "episodes.csv")] == ["0"]
    g.close()
    g2 = graph_factory(out, resume=True)
    g2.send(start(0, 0), end(0, 100), start(1, 200), end(1, 300),
            {"schema": S, "type": "suite_end", "episodes": 2, "stamp": 300})
    wait_for(lambda: g2.node.summary is not None, what="the summary")
    assert (g2.node.written, g2.node.skipped) == (1, 1)  # episode 1 ran again
    assert [r["reason"] for r in read_episodes(out / "episodes.csv")] == ["goal", "goal"]
    assert read_summary(out / "summary.csv")[0]["success_pct"] == 100.0
