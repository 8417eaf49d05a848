"""The codec: round trips keep what the wire keeps, and malformed messages fail clearly."""
import json
import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from std_msgs.msg import String

from arena_sim import codec
from arena_sim.codec import MessageError
from arena_sim.errors import ArenaError
from arena_sim.types import Observation
from arena_sim.world import World


def make_obs(**kw):
    scan = np.linspace(0.2, 3.4, 360).astype(np.float32)
    scan[::7] = np.inf
    base = dict(stamp=12_345_678_901, pose=np.array([3.25, 4.5, 2.9]), velocity=np.array([0.21, -0.7]),
                scan=scan, angle_min=-math.pi, angle_increment=2 * math.pi / 360, range_max=3.5,
                goal=np.array([20.0, 7.5]))
    base.update(kw)
    return Observation(**base)


def test_stamp_round_trip_and_errors():
    for ns in (0, 1, 999_999_999, 1_000_000_000, 123_456_789_012_345):
        assert codec.time_to_stamp(codec.stamp_to_time(ns)) == ns
    t = codec.stamp_to_time(1_500_000_001)
    assert (t.sec, t.nanosec) == (1, 500_000_001)
    for bad in (-1, 1.5, 2**31 * 10**9):
        with pytest.raises(MessageError):
            codec.stamp_to_time(bad)


def test_yaw_quaternion_round_trip():
    for yaw in np.linspace(-math.pi + 1e-9, math.pi, 101):
        assert codec.quaternion_to_yaw(codec.yaw_to_quaternion(yaw)) == pytest.approx(yaw, abs=1e-12)
    # 3.5 rad comes back wrapped into (-pi, pi]
    assert codec.quaternion_to_yaw(codec.yaw_to_quaternion(3.5)) == pytest.approx(3.5 - 2 * math.pi, abs=1e-12)
    q = codec.yaw_to_quaternion(0.0)
    q.w = 0.0
    with pytest.raises(MessageError, match="not a rotation"):
        codec.quaternion_to_yaw(q)


def test_observation_round_trip_keeps_values_and_rounds_like_the_wire():
    obs = make_obs(subgoal=np.array([4.0, 5.0]), local_plan=np.array([[3.25, 4.5], [3.6, 4.7], [4.0, 5.0]]),
                   obstacles=np.array([[1.0, 2.0, 0.1, -0.2, 0.25], [5.0, 6.0, 0.0, 0.3, 0.2]]))
    out = codec.roundtrip_observation(obs)
    assert out.stamp == obs.stamp
    np.testing.assert_allclose(out.pose, obs.pose, atol=1e-12)
    np.testing.assert_array_equal(out.velocity, obs.velocity)
    assert out.scan.dtype == np.float32 and out.scan.shape == (360,)
    np.testing.assert_array_equal(out.scan, obs.scan)  # +inf survives (REP-117)
    assert out.angle_min == float(np.float32(-math.pi)) and out.range_max == 3.5
    np.testing.assert_array_equal(out.goal, obs.goal)
    np.testing.assert_array_equal(out.subgoal, obs.subgoal)
    np.testing.assert_array_equal(out.local_plan, obs.local_plan)
    np.testing.assert_array_equal(out.obstacles, obs.obstacles.astype(np.float32).astype(float))
    # A second round trip changes nothing: the rounding is idempotent.
    again = codec.roundtrip_observation(out)
    for f in ("pose", "velocity", "scan", "goal", "subgoal", "local_plan", "obstacles"):
        np.testing.assert_array_equal(getattr(again, f), getattr(out, f))
    assert again.angle_increment == out.angle_increment


def test_round_trips_without_optional_parts():
    out = codec.roundtrip_observation(make_obs())
    assert out.subgoal is None and out.local_plan is None and out.obstacles is None


def test_serialization_changes_nothing_after_encoding():
    """Encoders pre-round float32 fields, so skipping CDR in headless mode is exact."""
    obs = make_obs(angle_increment=0.1234567891234, range_max=3.3333333333)
    a, b = codec.decode_scan(codec.wire(codec.encode_scan(obs))), codec.decode_scan(codec.encode_scan(obs))
    np.testing.assert_array_equal(a.ranges, b.ranges)
    assert (a.angle_min, a.angle_increment, a.range_max, a.stamp) == (b.angle_min, b.angle_increment, b.range_max,
                                                                      b.stamp)
    o1, o2 = codec.decode_odom(codec.wire(codec.encode_odom(obs))), codec.decode_odom(codec.encode_odom(obs))
    np.testing.assert_array_equal(o1[0], o2[0])
    path = np.random.default_rng(0).random((17, 2)) * 20
    np.testing.assert_array_equal(codec.decode_path(codec.wire(codec.encode_path(path, 5)))[0], path)
    ob = np.random.default_rng(1).random((9, 5))
    np.testing.assert_array_equal(codec.decode_obstacles(codec.wire(codec.encode_obstacles(ob, 5)))[0],
                                  codec.roundtrip_obstacles(ob))
    assert codec.decode_command(codec.wire(codec.encode_command(0.123456789, -2.5, 7))) == (0.123456789, -2.5, 7)


def test_command_pose_plan_round_trips():
    assert codec.roundtrip_command(0.3, -1.25, 100) == (0.3, -1.25)
    v, w, stamp = codec.decode_command(codec.encode_command(0.1, 0.2, 300_000_000))
    assert stamp == 300_000_000
    np.testing.assert_array_equal(codec.roundtrip_pose([1.5, -2.0]), [1.5, -2.0])
    np.testing.assert_allclose(codec.roundtrip_pose([1.5, -2.0, 1.0]), [1.5, -2.0, 1.0], atol=1e-12)
    assert codec.roundtrip_plan(np.zeros((0, 2))).shape == (0, 2)
    p = np.array([[0.0, 0.0], [1.0, 1.0]])
    np.testing.assert_array_equal(codec.roundtrip_plan(p), p)
    # Poses along a path face the next point (viewers draw arrows).
    msg = codec.encode_path(p, 0)
    assert codec.quaternion_to_yaw(msg.poses[0].pose.orientation) == pytest.approx(math.pi / 4)


def test_fast_path_encoder_matches_the_checked_message_constructors():
    """encode_path fills message slots directly; the result equals (field by field and on the
    wire) the Path built with rosidl's checked constructors."""
    from geometry_msgs.msg import Point, Pose, PoseStamped
    from nav_msgs.msg import Path
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Header

    pts = np.random.default_rng(3).random((23, 2)) * 10
    stamp = 12_345_678_900
    header = Header(stamp=codec.stamp_to_time(stamp), frame_id="map")
    yaws = np.arctan2(np.diff(pts[:, 1]), np.diff(pts[:, 0])).tolist()
    yaws.append(yaws[-1])
    ref = Path(header=header, poses=[
        PoseStamped(header=header, pose=Pose(position=Point(x=x, y=y), orientation=codec.yaw_to_quaternion(a)))
        for (x, y), a in zip(pts.tolist(), yaws)])
    msg = codec.encode_path(pts, stamp)
    assert serialize_message(msg) == serialize_message(ref)
    assert msg == ref
    assert codec.encode_path(pts[:1], stamp).poses[0].pose.orientation.w == 1.0  # one point: no heading
    assert len(codec.encode_path(np.zeros((0, 2)), stamp).poses) == 0


def test_map_round_trip_non_square():
    occ = np.zeros((7, 11), dtype=bool)
    occ[0, :] = occ[:, 0] = True
    occ[3, 5] = True
    world = World(occupied=occ, resolution=0.05, origin=(-1.5, 2.25), name="box")
    msg = codec.encode_map(world, 10)
    assert (msg.info.width, msg.info.height) == (11, 7)
    assert msg.data[3 * 11 + 5] == 100 and msg.data[1 * 11 + 1] == 0  # row 0 = smallest y
    back = codec.decode_map(codec.wire(msg), name="box")
    assert back.resolution == 0.05 and back.origin == (-1.5, 2.25)
    np.testing.assert_array_equal(back.occupied, occ)
    # Unknown (-1) counts as occupied, like the World does.
    msg.data[2 * 11 + 2] = -1
    assert codec.decode_map(msg).occupied[2, 2]


def test_shipped_map_round_trip():
    world = World.from_name_or_path("office")
    back = codec.roundtrip_world(world)
    np.testing.assert_array_equal(back.occupied, world.occupied)
    np.testing.assert_array_equal(back.distance, world.distance)


def test_bad_map_messages():
    world = World(occupied=np.zeros((4, 4), dtype=bool), resolution=0.1, origin=(0.0, 0.0))
    msg = codec.encode_map(world)
    msg.info.width = 5
    with pytest.raises(MessageError, match="width x height"):
        codec.decode_map(msg)
    msg = codec.encode_map(world)
    msg.info.origin.orientation = codec.yaw_to_quaternion(0.5)
    with pytest.raises(MessageError, match="yaw 0"):
        codec.decode_map(msg)
    msg = codec.encode_map(world)
    msg.header.frame_id = "odom"
    with pytest.raises(MessageError, match="frame_id 'odom'"):
        codec.decode_map(msg)


def test_bad_pose_path_command_messages():
    msg = codec.encode_goal([1.0, 2.0], 0)
    msg.header.frame_id = "base_link"
    with pytest.raises(MessageError, match="frame_id"):
        codec.decode_goal(msg)
    msg = codec.encode_goal([1.0, 2.0], 0)
    msg.pose.position.x = math.nan
    with pytest.raises(MessageError, match="not finite"):
        codec.decode_goal(msg)
    with pytest.raises(MessageError, match="shape"):
        codec.encode_path(np.zeros(4), 0)
    with pytest.raises(MessageError, match="non-finite"):
        codec.encode_path([[0.0, 1.0], [math.inf, 2.0]], 0)
    with pytest.raises(MessageError, match="pose must be"):
        codec.encode_pose([1.0, 2.0, 3.0, 4.0], 0)
    cmd = codec.encode_command(0.1, 0.0, 0)
    cmd.twist.angular.z = math.inf
    with pytest.raises(MessageError, match="cmd_vel"):
        codec.decode_command(cmd)
    path = codec.encode_path(np.ones((3, 2)), 0)
    path.poses[1].pose.position.y = math.nan
    with pytest.raises(MessageError, match="non-finite"):
        codec.decode_path(path)


def test_bad_scan_and_odom_messages():
    scan = codec.encode_scan(make_obs())
    scan.ranges = []
    with pytest.raises(MessageError, match="no ranges"):
        codec.decode_scan(scan)
    scan = codec.encode_scan(make_obs())
    scan.angle_increment = 0.0
    with pytest.raises(MessageError, match="angle_increment"):
        codec.decode_scan(scan)
    odom = codec.encode_odom(make_obs())
    odom.pose.pose.orientation.w = 0.0
    odom.pose.pose.orientation.z = 0.0
    with pytest.raises(MessageError, match="not a rotation"):
        codec.decode_odom(odom)


def test_stamp_mismatch_is_rejected():
    obs = make_obs()
    other = obs.replace(stamp=obs.stamp + 100_000_000)
    with pytest.raises(MessageError, match="does not match odom stamp"):
        codec.observation_from_messages(codec.encode_odom(obs), codec.encode_scan(other),
                                        codec.encode_goal(obs.goal, obs.stamp))


def test_obstacle_cloud_layout_and_bad_clouds():
    ob = np.array([[1.0, 2.0, 0.5, -0.5, 0.3]])
    msg = codec.encode_obstacles(ob, 0)
    assert [f.name for f in msg.fields] == ["x", "y", "vx", "vy", "radius"]
    assert msg.point_step == 20 and msg.width == 1 and len(msg.data) == 20
    assert codec.decode_obstacles(codec.encode_obstacles(None, 0))[0].shape == (0, 5)
    # A big-endian cloud with padding decodes too.
    big = codec.encode_obstacles(ob, 0)
    big.is_bigendian = True
    big.point_step = 24
    big.row_step = 24
    big.data = np.concatenate([ob.astype(">f4").view(np.uint8).ravel(), np.zeros(4, np.uint8)]).tobytes()
    np.testing.assert_array_equal(codec.decode_obstacles(big)[0], ob.astype(np.float32))
    missing = codec.encode_obstacles(ob, 0)
    missing.fields = missing.fields[:4]
    with pytest.raises(MessageError, match="missing field.*radius"):
        codec.decode_obstacles(missing)
    short = codec.encode_obstacles(ob, 0)
    short.data = short.data[:10]
    with pytest.raises(MessageError, match="bytes"):
        codec.decode_obstacles(short)
    with pytest.raises(MessageError, match=r"\(k, 5\)"):
        codec.encode_obstacles(np.zeros((2, 4)), 0)
    assert len(codec.obstacle_markers(ob, 0).markers) == 2  # DELETEALL + one cylinder


EVENTS = [
    {"schema": "arena.event/1", "type": "episode_start", "episode": 0, "scenario": "office/obstacles_5",
     "seed": [1, 0, 0], "start": [1.0, 2.0, 0.5], "goal": [20.0, 3.0], "stamp": 100},
    {"schema": "arena.event/1", "type": "collision", "episode": 0, "stamp": 200, "with": "wall", "id": -1,
     "position": [1.5, 2.0]},
    {"schema": "arena.event/1", "type": "replan", "episode": 0, "stamp": 300, "reason": "stuck"},
    {"schema": "arena.event/1", "type": "episode_end", "episode": 0, "stamp": 400, "reason": "goal",
     "time_s": 30.5, "path_m": 21.0, "collisions": 1, "trajectory": [[0.0, 1.0, 2.0, 0.5], [0.1, 1.1, 2.0, 0.5]],
     "collision_positions": [[1.5, 2.0]]},
    {"schema": "arena.event/1", "type": "suite_end", "episodes": 1, "stamp": 500},
]


@pytest.mark.parametrize("ev", EVENTS, ids=[e["type"] for e in EVENTS])
def test_event_round_trip(ev):
    msg = codec.encode_event(ev)
    assert isinstance(msg, String)
    assert codec.decode_event(msg) == ev
    assert codec.decode_event(msg.data) == ev


def test_event_encoding_accepts_numpy_scalars():
    ev = dict(EVENTS[1], position=np.array([1.5, 2.0]), id=np.int64(3), stamp=np.int64(7), **{"with": "obstacle"})
    assert codec.decode_event(codec.encode_event(ev))["position"] == [1.5, 2.0]


@pytest.mark.parametrize("text, match", [
    ("not json", "not valid JSON"),
    ("[1, 2]", "JSON object"),
    (json.dumps(dict(EVENTS[0], schema="arena.event/0")), "schema"),
    (json.dumps(dict(EVENTS[0], type="teleport")), "event type 'teleport'"),
    (json.dumps({k: v for k, v in EVENTS[3].items() if k != "reason"}), "missing key 'reason'"),
    (json.dumps(dict(EVENTS[3], reason="bored")), "key 'reason'"),
    (json.dumps(dict(EVENTS[2], reason="goal")), "key 'reason'"),
    (json.dumps(dict(EVENTS[1], stamp=1.5)), "key 'stamp'"),
    (json.dumps(dict(EVENTS[1], **{"with": "robot"})), "key 'with'"),
    (json.dumps(dict(EVENTS[0], start=[1, 2])), "key 'start'"),
    (json.dumps(dict(EVENTS[3], trajectory=[[0, 1, 2]])), "trajectory"),
    (json.dumps(dict(EVENTS[4], episodes=-1)), "key 'episodes'"),
    (json.dumps(dict(EVENTS[1], id=-2)), "key 'id'"),
    (json.dumps(dict(EVENTS[0], seed=1.5)), "key 'seed'"),
    (json.dumps(dict(EVENTS[0], scenario=5)), "key 'scenario'"),
    (json.dumps(dict(EVENTS[3], collision_positions=[[1.0]])), "key 'collision_positions'"),
])
def test_malformed_events(text, match):
    with pytest.raises(MessageError, match=match):
        codec.decode_event(String(data=text))


@pytest.mark.parametrize("bad", [[1, 2], dict(EVENTS[0], schema="arena.event/0"), dict(EVENTS[2], type="x"),
                                 {k: v for k, v in EVENTS[3].items() if k != "path_m"}, dict(EVENTS[1], id=-2),
                                 dict(EVENTS[3], trajectory=[[0, 1, 2]])])
def test_codec_and_evaluator_core_check_events_alike(bad):
    """One contract (arena_sim.events): the codec and arena_eval.metrics reject with the same message."""
    from arena_eval.metrics import MalformedEvent, parse_event
    with pytest.raises(MessageError) as codec_err:
        codec.validate_event(bad)
    with pytest.raises(MalformedEvent) as eval_err:
        parse_event(bad)
    assert str(codec_err.value) == str(eval_err.value)


def test_message_error_is_an_arena_error_and_nan_events_are_refused():
    assert issubclass(MessageError, ArenaError)
    with pytest.raises(MessageError, match="JSON"):
        codec.encode_event(dict(EVENTS[3], time_s=math.nan))


def test_topic_table_qos():
    from rclpy.qos import DurabilityPolicy, HistoryPolicy
    assert codec.qos_for("/map").durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert codec.qos_for("/goal_pose").durability == DurabilityPolicy.TRANSIENT_LOCAL
    ev = codec.qos_for("/arena/events")
    assert ev.history == HistoryPolicy.KEEP_ALL and ev.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert codec.TOPICS["/goal_pose"].msg_type is PoseStamped
