"""Evaluator core: per-episode metrics from a scripted event stream, malformed events, aggregation."""
import json
import logging
import math

import numpy as np
import pytest

from arena_eval.metrics import EpisodeCollector, MalformedEvent, aggregate, is_success, parse_event
from arena_sim.errors import ConfigError
from arena_sim.events import EVENT_SCHEMA
from arena_sim.seeds import episode_seed


def start(ep, stamp=0):
    return {"schema": EVENT_SCHEMA, "type": "episode_start", "episode": ep, "scenario": "s", "seed": [1, 0, ep],
            "start": [1.0, 2.0, 0.5], "goal": [10.0, 2.0], "stamp": stamp}


def replan(ep, stamp, reason="stuck"):
    return {"schema": EVENT_SCHEMA, "type": "replan", "episode": ep, "stamp": stamp, "reason": reason}


def collision(ep, stamp, pos=(3.0, 2.0)):
    return {"schema": EVENT_SCHEMA, "type": "collision", "episode": ep, "stamp": stamp, "with": "obstacle", "id": 2,
            "position": list(pos)}


def end(ep, reason="goal", time_s=40.0, path_m=12.5, collisions=0, stamp=400_000_000_000):
    return {"schema": EVENT_SCHEMA, "type": "episode_end", "episode": ep, "stamp": stamp, "reason": reason,
            "time_s": time_s, "path_m": path_m, "collisions": collisions,
            "trajectory": [[0.0, 1.0, 2.0, 0.5], [0.1, 1.03, 2.0, 0.5]],
            "collision_positions": [[3.0, 2.0]] * collisions}


def test_scripted_stream_gives_one_record_per_episode():
    c = EpisodeCollector()
    stream = [start(0), replan(0, 10), collision(0, 20), replan(0, 30, "off_course"), end(0, collisions=1),
              start(1, 500), end(1, reason="timeout", time_s=180.0, path_m=3.0),
              {"schema": EVENT_SCHEMA, "type": "suite_end", "episodes": 2, "stamp": 999}]
    recs = list(c.consume(stream))
    assert [r.episode for r in recs] == [0, 1]
    r0, r1 = recs
    assert (r0.reason, r0.success, r0.time_s, r0.path_m, r0.collisions, r0.replans) == ("goal", True, 40.0, 12.5, 1, 2)
    assert r0.seed == [1, 0, 0] and r0.start == (1.0, 2.0, 0.5) and r0.goal == (10.0, 2.0)
    assert r0.trajectory.shape == (2, 4) and r0.collision_positions.tolist() == [[3.0, 2.0]]
    assert (r1.reason, r1.success, r1.replans) == ("timeout", False, 0)
    assert c.suite_end["episodes"] == 2 and c.errors == 0


def test_json_text_is_accepted():
    c = EpisodeCollector()
    assert c.feed(json.dumps(start(3))) is None
    rec = c.feed(json.dumps(end(3)).encode())
    assert rec.episode == 3 and rec.success


@pytest.mark.parametrize("bad, fragment", [
    ("{not json", "not valid JSON"),
    ("[1, 2]", "must be a JSON object"),
    ({**end(0), "schema": "arena.event/2"}, "schema"),
    ({k: v for k, v in end(0).items() if k != "schema"}, "schema"),
    ({**end(0), "type": "episode_middle"}, "event type 'episode_middle'"),
    ({k: v for k, v in end(0).items() if k != "time_s"}, "missing key 'time_s'"),
    ({k: v for k, v in end(0).items() if k != "trajectory"}, "missing key 'trajectory'"),
    ({**end(0), "time_s": "40"}, "'time_s'"),
    ({**end(0), "time_s": float("nan")}, "'time_s'"),
    ({**end(0), "path_m": -1.0}, "'path_m'"),
    ({**end(0), "collisions": 1.5}, "'collisions'"),
    ({**end(0), "collisions": True}, "'collisions'"),
    ({**end(0), "reason": "crashed"}, "'reason'"),
    ({**end(0), "episode": -1}, "'episode'"),
    ({**end(0), "stamp": 1.5}, "'stamp'"),
    ({**end(0), "trajectory": [[0.0, 1.0, 2.0]]}, "'trajectory'"),
    ({**end(0), "trajectory": [[0.0, 1.0, 2.0, "x"]]}, "'trajectory'"),
    ({**end(0), "collision_positions": [[1.0]]}, "'collision_positions'"),
    ({**replan(0, 5), "reason": "bored"}, "'reason'"),
    ({**collision(0, 5), "with": "ghost"}, "'with'"),
    ({**collision(0, 5), "position": [1.0]}, "'position'"),
    ({**start(0), "goal": [1.0, None]}, "'goal'"),
    ({**start(0), "seed": {"spawn_key": [1]}}, "'seed'"),
    ({**start(0), "seed": 1.5}, "'seed'"),
    ({**start(0), "seed": {"entropy": 1, "spawn_key": 5}}, "'seed'"),
    ({**start(0), "scenario": None}, "'scenario'"),
    ({**collision(0, 5), "id": -2}, "'id'"),
    ({**end(0), "trajectory": [["0", "1", "2", "3"]]}, "'trajectory'"),
])
def test_malformed_events_are_logged_skipped_and_the_collector_keeps_running(bad, fragment, caplog):
    with pytest.raises(MalformedEvent, match=fragment.replace("(", r"\(")):
        parse_event(bad)
    c = EpisodeCollector()
    c.feed(start(0))
    with caplog.at_level(logging.ERROR, logger="arena_eval.metrics"):
        assert c.feed(bad) is None
    assert c.errors == 1 and any(fragment.split("'")[0] in r.getMessage() for r in caplog.records)
    rec = c.feed(end(0))  # the good episode_end still counts
    assert rec is not None and rec.success


def test_collision_positions_are_optional():
    ev = {k: v for k, v in end(0).items() if k != "collision_positions"}
    rec = EpisodeCollector().feed(ev)
    assert rec is not None and rec.collision_positions.shape == (0, 2)


def test_duplicate_end_and_late_replan_are_rejected_but_a_restart_reopens_the_episode():
    c = EpisodeCollector()
    c.feed(start(0))
    c.feed(replan(0, 1))
    assert c.feed(end(0)).replans == 1
    assert c.feed(end(0)) is None and c.errors == 1
    assert c.feed(replan(0, 2)) is None and c.errors == 2
    c.feed(start(0, 1000))  # next cell of a suite numbers from 0 again
    c.feed(replan(0, 1001))
    c.feed(replan(0, 1002))
    assert c.feed(end(0)).replans == 2


def test_a_replan_that_arrives_before_its_episode_start_is_counted():
    """The waypoint's events and the simulator's come from two publishers, which DDS does not
    order against each other: a replan may be delivered before the start of its episode."""
    c = EpisodeCollector()
    c.feed(replan(3, 510))
    c.feed(replan(3, 490))  # stamped before the start below: not of this episode
    c.feed(start(3, 500))
    c.feed(replan(3, 520))
    assert c.feed(end(3)).replans == 2 and c.errors == 0


def test_replans_are_counted_per_episode():
    c = EpisodeCollector()
    recs = list(c.consume([start(0), start(1), replan(1, 1), replan(0, 2), replan(1, 3), end(1), end(0)]))
    assert [(r.episode, r.replans) for r in recs] == [(1, 2), (0, 1)]


@pytest.mark.parametrize("reason, collisions, time_s, ok", [
    ("goal", 0, 50.0, True),
    ("goal", 1, 50.0, True),  # one collision is still a success
    ("goal", 2, 50.0, False),  # two are not
    ("goal", 0, 180.0, True),  # at the limit
    ("goal", 0, 180.1, False),  # beyond the 180 s timeout
    ("timeout", 0, 180.0, False),
    ("stalled", 0, 10.0, False),
    ("aborted", 0, 10.0, False),
    ("collision", 1, 10.0, False),
])
def test_success_rule(reason, collisions, time_s, ok):
    assert is_success(reason, collisions, time_s) is ok
    rec = EpisodeCollector().feed(end(0, reason=reason, collisions=collisions, time_s=time_s))
    assert rec.success is ok


def row(planner="dwa", map_="office", n=10, v=0.2, success=True, t=40.0, p=12.0, coll=0, replans=0):
    return {"planner": planner, "map": map_, "obstacles": n, "speed": v, "success": success, "time_s": t,
            "path_m": p, "collisions": coll, "replans": replans}


def test_aggregation_means_over_successes_totals_collisions():
    rows = [row(t=40.0, p=10.0, coll=1, replans=2), row(t=60.0, p=14.0, coll=0, replans=0),
            row(success=False, t=180.0, p=3.0, coll=5, replans=4),
            row(v=0.3, success=False, t=180.0, p=2.0, coll=2), row(planner="mpc", t=30.0)]
    s = aggregate(rows)
    assert [(c.planner, c.speed) for c in s] == [("dwa", 0.2), ("dwa", 0.3), ("mpc", 0.2)]
    a = s[0]
    assert a.episodes == 3 and a.success_pct == pytest.approx(200 / 3)
    assert a.time_s == 50.0 and a.path_m == 12.0  # the failed episode's 180 s is not in the mean
    assert a.collisions == 6 and a.replans_mean == 2.0
    assert s[1].success_pct == 0.0 and math.isnan(s[1].time_s) and math.isnan(s[1].path_m) and s[1].collisions == 2
    assert s[2].success_pct == 100.0 and s[2].time_s == 30.0


def test_episode_seed_is_the_seed_sequence_of_the_three_indices():
    a = episode_seed(1, 4, 7)
    assert a.entropy == np.random.SeedSequence([1, 4, 7]).entropy
    assert (np.random.default_rng(a).random(3) == np.random.default_rng(np.random.SeedSequence([1, 4, 7])).random(3)).all()
    assert (np.random.default_rng(episode_seed(1, 4, 8)).random(3) != np.random.default_rng(a).random(3)).all()
    for bad in ((-1, 0, 0), (1, 0.5, 0), (True, 0, 0)):
        with pytest.raises(ConfigError):
            episode_seed(*bad)
