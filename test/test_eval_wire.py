"""The headless loop's three round trips: messages (codec), bytes (cdr) and values (wire_values)
give the same values bit for bit, and a suite's episodes the same rows with bytes or values."""
import dataclasses
import math

import numpy as np
import pytest

from arena_eval.cell import CellRunner, CellSpec
from arena_sim import cdr, codec, wire_values
from arena_sim.codec import MessageError
from arena_sim.errors import ConfigError
from arena_sim.types import Observation

FIELDS = ("stamp", "pose", "velocity", "scan", "angle_min", "angle_increment", "range_max", "goal", "subgoal",
          "local_plan", "obstacles", "range_min")
ROUND_TRIPS = (cdr, wire_values)


def assert_identical(a: Observation, b: Observation):
    for f in FIELDS:
        x, y = getattr(a, f), getattr(b, f)
        if x is None or y is None:
            assert x is None and y is None, f
            continue
        assert type(x) is type(y), f
        x, y = np.asarray(x), np.asarray(y)
        assert (x.dtype, x.shape, x.tobytes()) == (y.dtype, y.shape, y.tobytes()), f


def random_obs(rng, i):
    beams = int(rng.integers(1, 400))
    scan = rng.uniform(0.05, 40.0, beams).astype(np.float32 if i % 2 else np.float64)  # a float64 scan rounds too
    scan[rng.random(beams) < 0.3] = np.inf
    yaw = [0.0, -0.0, math.pi, -math.pi, 1e-300, 40.0][i % 6] if i % 5 == 0 else float(rng.uniform(-10, 10))
    return Observation(
        stamp=int(rng.integers(0, 2**50)), pose=np.r_[rng.normal(size=2) * 10, yaw], velocity=rng.normal(size=2),
        scan=scan, angle_min=float(rng.uniform(-4, 0)), angle_increment=float(rng.uniform(1e-4, 0.1)),
        range_max=float(rng.uniform(1, 30)), goal=rng.normal(size=2) * 20,
        subgoal=rng.normal(size=2) if i % 2 else None,
        local_plan=rng.normal(size=(int(rng.integers(0, 40)), 2)) if i % 3 else None,
        obstacles=rng.normal(size=(int(rng.integers(0, 6)), 5)) if i % 4 == 0 else None,
        range_min=float(rng.uniform(0, 0.2)))


def test_every_round_trip_gives_the_message_round_trips_values_bit_for_bit():
    rng = np.random.default_rng(7)
    for i in range(400):
        obs = random_obs(rng, i)
        reference = codec.roundtrip_observation(obs)
        v, w = rng.normal(size=2)
        path = rng.normal(size=(int(rng.integers(0, 50)), 2)) * 3
        pose = rng.normal(size=2 + i % 2) * 5
        obstacles = rng.normal(size=(int(rng.integers(0, 6)), 5))
        for rt in ROUND_TRIPS:
            assert_identical(rt.roundtrip_observation(obs), reference)
            assert rt.roundtrip_command(v, w, 5) == codec.roundtrip_command(v, w, 5)
            assert rt.roundtrip_plan(path, 9).tobytes() == codec.roundtrip_plan(path, 9).tobytes()
            assert rt.roundtrip_pose(pose, 9).tobytes() == codec.roundtrip_pose(pose, 9).tobytes()
            assert rt.roundtrip_obstacles(obstacles, 9).tobytes() == codec.roundtrip_obstacles(obstacles, 9).tobytes()


@pytest.mark.parametrize("bad", [
    dict(pose=np.array([np.nan, 0.0, 0.0])), dict(velocity=np.array([0.0, np.inf])), dict(scan=np.zeros(0, np.float32)),
    dict(angle_increment=0.0), dict(range_max=-1.0), dict(stamp=-5), dict(goal=np.array([np.nan, 1.0])),
    dict(local_plan=np.array([[0.0, np.nan]])), dict(local_plan=np.zeros(3)), dict(obstacles=np.zeros((2, 4))),
    dict(obstacles=np.full((1, 5), np.inf)), dict(subgoal=np.array([np.inf, 0.0])),
])
def test_every_round_trip_rejects_what_the_message_round_trip_rejects(bad):
    obs = random_obs(np.random.default_rng(1), 1).replace(**bad)
    with pytest.raises(MessageError):
        codec.roundtrip_observation(obs)
    for rt in ROUND_TRIPS:
        with pytest.raises(MessageError):
            rt.roundtrip_observation(obs)


@pytest.mark.parametrize("planner, map_", [("dwa", "office"), ("cadrl", "empty")])  # cadrl: /obstacles too
def test_bytes_values_and_messages_give_the_same_episode_rows(planner, map_):
    rows = {}
    for wire in ("bytes", "values", "messages"):
        runner = CellRunner(CellSpec(planner, map_, 10, 0.3, seed=11, cell_index=4, wire=wire))
        rows[wire] = [runner.run(k) for k in range(2)]
    for a, b in [*zip(rows["bytes"], rows["values"]), *zip(rows["bytes"], rows["messages"])]:
        for f in dataclasses.fields(a):
            x, y = getattr(a, f.name), getattr(b, f.name)
            if isinstance(x, np.ndarray):
                assert x.tobytes() == y.tobytes(), f.name  # the whole trajectory, bit for bit
            else:
                assert x == y, f.name
        assert len(a.trajectory) > 50  # a real episode, not an instant end


def test_an_unknown_wire_is_a_clear_error():
    with pytest.raises(ConfigError, match="wire 'fast' must be one of bytes, values, messages, none"):
        CellRunner(CellSpec("dwa", "empty", 5, 0.1, seed=1, wire="fast"))
