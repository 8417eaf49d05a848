"""python -m arena_sim.topic: YAML for every message of the table, echo/list/hz over DDS."""
import math

import numpy as np
import pytest
import yaml

from arena_sim import codec, topic
from arena_sim.errors import ArenaError
from arena_sim.types import Observation
from arena_sim.world import World
from ros_sim_harness import Harness

EVENT = {"schema": "arena.event/1", "type": "suite_end", "episodes": 1, "stamp": 500}


def sample_messages() -> dict:
    """One message per topic of the table, as the nodes encode them."""
    scan = np.full(360, np.inf, np.float32)
    scan[:4] = [0.5, 1.0, 1.5, 2.0]
    t = 1_500_000_000
    obs = Observation(stamp=t, pose=np.array([1.0, 2.0, 0.5]), velocity=np.array([0.2, 0.1]), scan=scan,
                      angle_min=-math.pi, angle_increment=2 * math.pi / 360, range_max=3.5, goal=np.array([5.0, 6.0]))
    obstacles = np.array([[3.0, 4.0, 0.1, 0.0, 0.25]])
    path = np.array([[1.0, 2.0], [1.5, 2.5]])
    world = World(occupied=np.eye(4, dtype=bool), resolution=0.1, origin=(0.0, 0.0))
    return {"/clock": codec.encode_clock(t), "/map": codec.encode_map(world), "/scan": codec.encode_scan(obs),
            "/odom": codec.encode_odom(obs), "/goal_pose": codec.encode_goal(obs.goal, t),
            "/plan": codec.encode_path(path, t), "/subgoal": codec.encode_subgoal([1.5, 2.5], t),
            "/local_plan": codec.encode_path(path, t), "/cmd_vel": codec.encode_command(0.3, -0.5, t),
            "/obstacles": codec.encode_obstacles(obstacles, t), "/obstacles/markers": codec.obstacle_markers(obstacles, t),
            "/arena/events": codec.encode_event(EVENT)}


def test_every_table_message_prints_as_yaml():
    msgs = sample_messages()
    assert set(msgs) == set(codec.TOPICS)
    docs = {t: yaml.safe_load(topic.message_to_yaml(m)) for t, m in msgs.items()}
    assert docs["/scan"]["ranges"][:5] == [0.5, 1.0, 1.5, 2.0, math.inf] and len(docs["/scan"]["ranges"]) == 360
    assert docs["/scan"]["header"]["frame_id"] == "base_scan"
    assert docs["/odom"]["pose"]["pose"]["position"] == {"x": 1.0, "y": 2.0, "z": 0.0}
    assert len(docs["/odom"]["pose"]["covariance"]) == 36
    assert docs["/clock"]["clock"] == {"sec": 1, "nanosec": 500_000_000}
    assert docs["/map"]["data"] == [100, 0, 0, 0, 0, 100, 0, 0, 0, 0, 100, 0, 0, 0, 0, 100]
    assert [p["pose"]["position"]["x"] for p in docs["/plan"]["poses"]] == [1.0, 1.5]
    assert docs["/cmd_vel"]["twist"]["angular"]["z"] == -0.5
    assert [f["name"] for f in docs["/obstacles"]["fields"]] == ["x", "y", "vx", "vy", "radius"]
    assert len(docs["/obstacles/markers"]["markers"]) == 2
    assert yaml.safe_load(topic.message_to_yaml(msgs["/arena/events"]))["data"] == codec.encode_event(EVENT).data
    short = yaml.safe_load(topic.message_to_yaml(msgs["/scan"], no_arr=True))
    assert short["ranges"] == "<sequence<float>, length: 360>"


def test_resolve_type():
    from sensor_msgs.msg import LaserScan
    assert topic.resolve_type("sensor_msgs/msg/LaserScan") is LaserScan
    assert topic.resolve_type("sensor_msgs/LaserScan") is LaserScan
    with pytest.raises(ArenaError, match="not installed"):
        topic.resolve_type("nosuch_msgs/msg/Thing")
    with pytest.raises(ArenaError, match="package/msg/Name"):
        topic.resolve_type("LaserScan")


@pytest.fixture
def publisher(tmp_path, monkeypatch):
    """A node publishing one sample of every topic at 20 Hz (latched ones once) in a fresh domain."""
    monkeypatch.setenv("ROS_LOG_DIR", str(tmp_path / "ros_log"))
    h = Harness()
    node = h.add(__import__("rclpy").create_node("sample_publisher", context=h.context))
    msgs = sample_messages()
    pubs = {t: node.create_publisher(codec.TOPICS[t].msg_type, t, codec.qos_for(t)) for t in msgs}
    latched = ("/map", "/goal_pose", "/plan")
    for t in latched:
        pubs[t].publish(msgs[t])
    pubs["/arena/events"].publish(msgs["/arena/events"])
    pubs["/arena/events"].publish(codec.encode_event(dict(EVENT, episodes=2, stamp=600)))

    def tick():
        for t, m in msgs.items():
            if t not in latched and t != "/arena/events":
                pubs[t].publish(m)

    node.create_timer(0.05, tick)
    yield h
    h.close()


def run_tool(capsys, *args) -> tuple[int, str, str]:
    rc = topic.main(list(args))
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_echo_works_on_every_topic_of_the_table(publisher, capsys):
    d = str(publisher.domain_id)
    for name in codec.TOPICS:
        rc, out, err = run_tool(capsys, "--domain-id", d, "echo", name, "--once", "--timeout", "30")
        assert rc == 0, f"{name}: {err}"
        doc = yaml.safe_load(out.split("\n---\n")[0])
        assert isinstance(doc, dict) and doc, name
    rc, out, _ = run_tool(capsys, "--domain-id", d, "echo", "/scan", "--once")
    assert len(yaml.safe_load(out.split("\n---\n")[0])["ranges"]) == 360
    # The whole latched event history arrives, in order.
    rc, out, _ = run_tool(capsys, "--domain-id", d, "echo", "/arena/events", "--count", "2", "--timeout", "30")
    docs = [yaml.safe_load(part) for part in out.split("---\n") if part.strip()]
    assert [codec.decode_event(doc["data"])["stamp"] for doc in docs] == [500, 600]


def test_list_and_hz(publisher, capsys):
    d = str(publisher.domain_id)
    rc, out, _ = run_tool(capsys, "--domain-id", d, "list", "-t")
    assert rc == 0 and "/scan [sensor_msgs/msg/LaserScan]" in out and "/arena/events [std_msgs/msg/String]" in out
    rc, out, _ = run_tool(capsys, "--domain-id", d, "hz", "/odom", "--count", "30", "--timeout", "30")
    assert rc == 0 and "average rate:" in out
    rate = float(out.split("average rate:")[1].split()[0])
    assert 2.0 < rate < 200.0  # published at 20 Hz; the machine may be busy


def test_echo_timeout_and_bad_arguments(capsys, tmp_path, monkeypatch):
    monkeypatch.setenv("ROS_LOG_DIR", str(tmp_path / "ros_log"))
    rc, _, err = run_tool(capsys, "--domain-id", "231", "echo", "/nothing_here", "--timeout", "0.3")
    assert rc == 1 and "no message on /nothing_here" in err
    rc, _, err = run_tool(capsys, "--domain-id", "500", "list")
    assert rc == 2 and "--domain-id 500" in err
    with pytest.raises(SystemExit) as e:
        topic.main(["frobnicate"])
    assert e.value.code == 2


@pytest.mark.parametrize("argv", [["--domain-id", "7", "list"], ["list", "--domain-id", "7"],
                                  ["--domain-id", "3", "echo", "/odom", "--domain-id", "7"]])
def test_domain_id_before_or_after_the_command(argv):
    # README writes `python -m arena_sim.topic list --domain-id N`; both orders work, the last wins.
    assert topic.build_parser().parse_args(argv).domain_id == 7


def test_domain_id_defaults_when_not_given():
    assert topic.build_parser().parse_args(["hz", "/scan"]).domain_id is None
