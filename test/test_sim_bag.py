"""rosbag2 (MCAP) bags: written with rosbags, read back by an independent reader (mcap +
mcap-ros2-support), stamps from the messages, a bag cut by kill -9, bad input."""
from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")

from arena_sim import codec  # noqa: E402
from arena_sim.bag import (RECORD_TOPICS, BagError, BagWriter, bag_file, free_bag_path, msgtype_name,  # noqa: E402
                           parse_topics, read_messages, stamp_of)
from arena_sim.types import Observation  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def obs(stamp: int) -> Observation:
    return Observation(stamp=stamp, pose=np.array([1.0, 2.0, 0.5]), velocity=np.array([0.1, 0.0]),
                       scan=np.full(360, 2.0, np.float32), angle_min=-np.pi, angle_increment=2 * np.pi / 360,
                       range_max=3.5, goal=np.array([5.0, 5.0]))


def independent_read(bag: Path) -> list[tuple[str, str, int, object]]:
    """(topic, schema name, log time, decoded message) with the mcap packages, not rosbags."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    with open(bag_file(bag), "rb") as f:
        return [(ch.topic, sch.name, m.log_time, dm)
                for sch, ch, m, dm in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages()]


def test_written_messages_read_back_independently_with_types_and_stamps(tmp_path):
    bag = tmp_path / "b"
    w = BagWriter(bag)
    for k in range(3):
        o = obs(k * 100_000_000)
        w.write_message("/odom", codec.encode_odom(o))
        w.write_message("/scan", codec.encode_scan(o, 0.1))
        w.write_message("/clock", codec.encode_clock(o.stamp))
    w.write_message("/arena/events", codec.encode_event(
        {"schema": codec.EVENT_SCHEMA, "type": "suite_end", "episodes": 0, "stamp": 250_000_000}))
    w.write_message("/obstacles/markers", codec.obstacle_markers(np.zeros((0, 5)), 0))  # not a recorded topic
    w.close()
    assert (bag / "metadata.yaml").is_file()
    got = independent_read(bag)
    assert sorted({(t, s) for t, s, _, _ in got}) == [("/arena/events", "std_msgs/msg/String"),
                                                       ("/clock", "rosgraph_msgs/msg/Clock"),
                                                       ("/odom", "nav_msgs/msg/Odometry"),
                                                       ("/scan", "sensor_msgs/msg/LaserScan")]
    odom = [(lt, m) for t, _, lt, m in got if t == "/odom"]
    assert [lt for lt, _ in odom] == [0, 100_000_000, 200_000_000]
    assert odom[1][1].pose.pose.position.x == pytest.approx(1.0) and odom[1][1].header.stamp.nanosec == 100_000_000
    assert next(lt for t, _, lt, _ in got if t == "/arena/events") == 250_000_000
    assert w.counts["/odom"] == 3 and "/obstacles/markers" not in w.counts


def test_every_recorded_topic_has_its_contract_type_and_a_stamp_at_its_start():
    assert msgtype_name("/odom") == "nav_msgs/msg/Odometry" and msgtype_name("/cmd_vel") == "geometry_msgs/msg/TwistStamped"
    from rclpy.serialization import serialize_message
    t = 7_250_000_000
    samples = {"/clock": codec.encode_clock(t), "/odom": codec.encode_odom(obs(t)), "/scan": codec.encode_scan(obs(t)),
               "/goal_pose": codec.encode_goal(np.array([1.0, 1.0]), t), "/plan": codec.encode_path(np.eye(2), t),
               "/subgoal": codec.encode_subgoal(np.array([1.0, 1.0]), t),
               "/local_plan": codec.encode_path(np.eye(2), t), "/cmd_vel": codec.encode_command(0.1, 0.2, t),
               "/obstacles": codec.encode_obstacles(np.ones((2, 5)), t),
               "/arena/events": codec.encode_event({"schema": codec.EVENT_SCHEMA, "type": "suite_end",
                                                    "episodes": 1, "stamp": t})}
    from arena_sim.world import World
    samples["/map"] = codec.encode_map(World.from_name_or_path("empty"), t)
    assert set(samples) == set(RECORD_TOPICS)
    for topic, msg in samples.items():
        assert stamp_of(topic, serialize_message(msg)) == t, topic


def test_a_bag_killed_after_a_checkpoint_keeps_what_came_before(tmp_path):
    """kill -9 of the writing process: no metadata.yaml, no summary, a partial last chunk;
    everything up to the last checkpoint (an episode end) is read back."""
    bag = tmp_path / "killed"
    script = textwrap.dedent(f"""
        import os, signal, numpy as np
        from arena_sim import codec
        from arena_sim.bag import BagWriter
        w = BagWriter({str(bag)!r})
        for k in range(50):
            w.write_message("/clock", codec.encode_clock(k * 100_000_000))
        w.checkpoint()
        for k in range(50, 60):
            w.write_message("/clock", codec.encode_clock(k * 100_000_000))
        os.kill(os.getpid(), signal.SIGKILL)
    """)
    r = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == -9, r.stderr
    assert not (bag / "metadata.yaml").exists()
    stamps = [s for t, s, _ in read_messages(bag)]
    assert stamps[:50] == [k * 100_000_000 for k in range(50)] and len(stamps) in (50, 60)


def test_topic_lists_and_paths(tmp_path):
    assert parse_topics("/odom, /scan") == ("/scan", "/odom")  # in the contract's order
    with pytest.raises(BagError, match="/nope"):
        parse_topics("/odom,/nope")
    with pytest.raises(BagError, match="no topic"):
        parse_topics(" , ")
    (tmp_path / "cell").mkdir()
    (tmp_path / "cell.1").mkdir()
    assert free_bag_path(tmp_path, "cell") == tmp_path / "cell.2"


def test_no_bag_and_no_mcap_are_one_line_errors(tmp_path):
    with pytest.raises(BagError, match="no rosbag2 MCAP bag"):
        bag_file(tmp_path)
    fake = tmp_path / "x.mcap"
    fake.write_bytes(b"this is not an mcap file at all")
    with pytest.raises(BagError, match="not an MCAP file"):
        list(read_messages(fake))
    BagWriter(tmp_path / "taken").close()
    with pytest.raises(BagError, match="cannot write a bag there"):
        BagWriter(tmp_path / "taken")
