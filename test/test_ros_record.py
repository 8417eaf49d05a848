"""Recording and replay: a lockstep suite recorded by the recorder node (``bringup --record``), read
back by an independent reader; the headless recording of the same episode; GIF and PNG replays;
bad input to each command."""
from __future__ import annotations

import csv
import json
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

from test_ros_nav_graph import SCENARIO, run_bringup  # noqa: E402

from arena_sim.bag import BagWriter, decode, read_messages  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SEED = 5
CELL = "dwa_empty_o2_v0.15_s5"
CONTRACT_TYPES = {"/clock": "rosgraph_msgs/msg/Clock", "/map": "nav_msgs/msg/OccupancyGrid",
                  "/scan": "sensor_msgs/msg/LaserScan", "/odom": "nav_msgs/msg/Odometry",
                  "/goal_pose": "geometry_msgs/msg/PoseStamped", "/plan": "nav_msgs/msg/Path",
                  "/subgoal": "geometry_msgs/msg/PoseStamped", "/local_plan": "nav_msgs/msg/Path",
                  "/cmd_vel": "geometry_msgs/msg/TwistStamped", "/obstacles": "sensor_msgs/msg/PointCloud2",
                  "/arena/events": "std_msgs/msg/String"}


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("record")
    scenario = tmp / "scenario.yaml"
    scenario.write_text(SCENARIO)
    common = ["--map", "empty", "--scenario", str(scenario), "--planner", "dwa", "--episodes", "1",
              "--seed", str(SEED), "--record"]
    ros = run_bringup(common + ["--out", str(tmp / "ros")], tmp)
    assert ros.returncode == 0, ros.stdout[-3000:] + ros.stderr[-2000:]
    headless = subprocess.run([sys.executable, "-m", "arena_eval.run"] + common + ["--out", str(tmp / "headless")],
                              cwd=ROOT, capture_output=True, text=True, timeout=180)
    assert headless.returncode == 0, headless.stderr[-2000:]
    return tmp


def by_stamp(bag: Path) -> dict[str, dict[int, list]]:
    """{topic: {stamp: [distinct decoded messages]}} (a lockstep re-send repeats a message)."""
    out: dict = defaultdict(lambda: defaultdict(list))
    for topic, stamp, raw in read_messages(bag):
        msg = decode(topic, raw)
        if msg not in out[topic][stamp]:
            out[topic][stamp].append(msg)
    return out


def test_the_recorded_suite_reads_back_independently_and_matches_the_evaluator(recorded):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    bag = recorded / "ros" / "bags" / CELL
    assert (bag / "metadata.yaml").is_file()
    row = next(csv.DictReader(open(recorded / "ros" / "episodes.csv")))
    steps = round(float(row["time_s"]) / 0.1)
    types, times, events = {}, defaultdict(list), []
    with open(next(bag.glob("*.mcap")), "rb") as f:
        for schema, channel, message, decoded in make_reader(f, decoder_factories=[DecoderFactory()]
                                                             ).iter_decoded_messages(log_time_order=False):
            types[channel.topic] = schema.name
            times[channel.topic].append(message.log_time)
            if channel.topic == "/arena/events":
                events.append(json.loads(decoded.data))
    assert types == CONTRACT_TYPES
    for topic, ts in times.items():
        assert ts == sorted(ts), f"{topic}: stamps go back"
    # One observation per step plus the first; one command, subgoal and local plan per step.
    for topic in ("/odom", "/scan", "/obstacles"):
        assert len(set(times[topic])) == steps + 1, topic
    for topic in ("/cmd_vel", "/subgoal", "/local_plan"):
        assert len(set(times[topic])) == steps, topic
    assert len(set(times["/goal_pose"])) == 1 and len(times["/map"]) == 1
    end = next(e for e in events if e["type"] == "episode_end")
    assert (end["reason"], f"{end['time_s']:.2f}", f"{end['path_m']:.3f}", str(end["collisions"])) == (
        row["reason"], row["time_s"], row["path_m"], row["collisions"])
    assert sum(e["type"] == "replan" for e in events) == int(row["replans"])
    assert [e["type"] for e in events if e["type"] in ("episode_start", "suite_end")] == ["episode_start", "suite_end"]


def test_the_headless_recording_holds_the_same_messages(recorded):
    ros = by_stamp(recorded / "ros" / "bags" / CELL)
    headless = by_stamp(recorded / "headless" / "bags" / CELL)
    assert set(ros) == set(headless) == set(CONTRACT_TYPES)
    for topic in CONTRACT_TYPES:
        assert ros[topic] == headless[topic], topic


def replay(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "arena_eval.replay", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=180)


def test_replay_writes_a_gif_with_one_frame_per_half_second_and_a_png(recorded, tmp_path):
    from PIL import Image

    from arena_eval.replay import frame_stamps, track_from_bag
    bag = recorded / "ros" / "bags" / CELL
    r = replay(bag, "--episode", 0, "--out", tmp_path / "ep0.gif")
    assert r.returncode == 0, r.stderr[-2000:]
    expected = len(frame_stamps(track_from_bag(bag, 0), 0.5))
    with Image.open(tmp_path / "ep0.gif") as gif:
        assert gif.n_frames == expected and gif.size == (512, 512)
    assert f"{expected} frames (goal)" in r.stdout
    r = replay(bag, "--episode", 0, "--frame", 5, "--out", tmp_path / "t5.png")
    assert r.returncode == 0 and "t = 5.0 s" in r.stdout and (tmp_path / "t5.png").stat().st_size > 1000
    # Without a bag: the results directory's trajectory file.
    r = replay(recorded / "headless", "--episode", 0, "--frame", 5, "--out", tmp_path / "traj.png")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "traj.png").is_file()


def test_replay_bad_input_is_one_line(recorded, tmp_path):
    bag = recorded / "ros" / "bags" / CELL
    clock_only = tmp_path / "clock_only"
    from arena_sim import codec
    w = BagWriter(clock_only, ("/clock",))
    w.write_message("/clock", codec.encode_clock(0))
    w.close()
    cases = [((tmp_path, "--episode", 0), "no rosbag2 MCAP bag"),
             ((tmp_path / "missing", "--episode", 0), "no such bag"),
             ((clock_only, "--episode", 0), "no /odom"),
             ((bag, "--episode", 4), "episode 4 is not in this bag (episodes there: 0)"),
             ((bag, "--episode", 0, "--out", tmp_path / "x.avi"), "write a .gif or an .mp4"),
             ((recorded / "headless", "--episode", 3), "no trajectory of episode 3")]
    for args, needle in cases:
        r = replay(*args)
        assert r.returncode == 2 and needle in r.stderr and len(r.stderr.strip().splitlines()) == 1, (args, r.stderr)


@pytest.mark.parametrize("module, args, needle", [
    ("arena_eval.run", ["--record-topics", "/odom"], "give --record too"),
    ("arena_eval.run", ["--record", "--record-topics", "/odom,/nope"], "/nope"),
    ("arena_eval.run", ["--record-episodes", "0,9"], "0..1 (not 9)"),
    ("arena_eval.run", ["--record-episodes", "a"], "comma-separated"),
    ("arena_sim.bringup", ["--record-topics", "/odom"], "give --record too"),
    ("arena_sim.bringup", ["--record", "--record-topics", "/tf"], "/tf"),
])
def test_record_options_bad_forms(tmp_path, module, args, needle):
    base = ["--map", "empty", "--planner", "dwa", "--episodes", "2", "--out", str(tmp_path / "out")]
    r = subprocess.run([sys.executable, "-m", module] + base + args, cwd=ROOT, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2 and needle in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not (tmp_path / "out" / "bags").exists()


def test_headless_record_needs_an_out_dir():
    r = subprocess.run([sys.executable, "-m", "arena_eval.run", "--map", "empty", "--planner", "dwa", "--record"],
                       cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "give --out" in r.stderr


def test_record_episodes_writes_one_bag_per_listed_episode(tmp_path):
    scenario = tmp_path / "scenario.yaml"
    scenario.write_text(SCENARIO)
    r = subprocess.run([sys.executable, "-m", "arena_eval.run", "--map", "empty", "--scenario", str(scenario),
                        "--planner", "dwa", "--episodes", "2", "--seed", str(SEED), "--out", str(tmp_path / "out"),
                        "--record-episodes", "1", "--record-topics", "/odom,/arena/events"],
                       cwd=ROOT, capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, r.stderr[-2000:]
    bags = sorted(p.name for p in (tmp_path / "out" / "bags").iterdir())
    assert bags == [f"{CELL}_ep1"]
    got = by_stamp(tmp_path / "out" / "bags" / bags[0])
    assert set(got) == {"/odom", "/arena/events"}
    events = [json.loads(m.data) for ms in got["/arena/events"].values() for m in ms]
    assert {e["episode"] for e in events if "episode" in e} == {1}
    assert (tmp_path / "out" / "bags" / bags[0] / "metadata.yaml").is_file()
