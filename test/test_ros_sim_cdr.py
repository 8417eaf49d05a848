"""arena_sim.cdr: its bytes are the messages rclpy serializes, its readers give what the codec's
decoders give, and malformed bytes fail with a MessageError."""
import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped, TwistStamped
from nav_msgs.msg import Odometry, Path
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import LaserScan

from arena_sim import cdr, codec
from arena_sim.codec import MessageError
from arena_sim.types import Observation


def random_obs(rng, beams=360):
    scan = rng.uniform(0.1, 3.5, beams).astype(np.float32)
    scan[rng.random(beams) < 0.3] = np.inf
    return Observation(stamp=int(rng.integers(0, 2**50)), pose=np.r_[rng.normal(size=2) * 10, rng.uniform(-7, 7)],
                       velocity=rng.normal(size=2), scan=scan, angle_min=float(rng.uniform(-4, 0)),
                       angle_increment=float(rng.uniform(1e-3, 0.1)), range_max=float(rng.uniform(1, 30)),
                       goal=rng.normal(size=2), range_min=float(rng.uniform(0, 0.2)))


def assert_same(a, b):
    """Equal decoded values, bit for bit (arrays, scalars, tuples, Scans)."""
    if isinstance(a, codec.Scan):
        assert isinstance(b, codec.Scan)
        a, b = tuple(vars(a).values()), tuple(vars(b).values())
    if isinstance(a, tuple):
        assert isinstance(b, tuple) and len(a) == len(b)
        for x, y in zip(a, b):
            assert_same(x, y)
        return
    if isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
        return
    assert type(a) is type(b) and (a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b)))


@pytest.mark.parametrize("n", [0, 1, 2, 3, 17, 64])
def test_path_bytes_are_the_serialized_message_and_read_back_like_the_codec(n):
    rng = np.random.default_rng(n)
    pts = rng.normal(size=(n, 2)) * 5
    stamp = int(rng.integers(0, 2**50))
    data = cdr.path_bytes(pts, stamp)
    msg = codec.encode_path(pts, stamp)
    assert len(data) == len(serialize_message(msg))
    assert deserialize_message(data, Path) == msg
    assert_same(cdr.path_from_bytes(serialize_message(msg)), codec.decode_path(msg))
    assert_same(cdr.path_from_bytes(data), codec.decode_path(msg))


def test_path_reader_takes_poses_of_any_frame_ids():
    # Another publisher may stamp and name each pose differently: the layout shifts per pose.
    msg = codec.encode_path(np.arange(12.0).reshape(6, 2), 5)
    poses = [PoseStamped() for _ in range(6)]
    for k, (ps, src) in enumerate(zip(poses, msg.poses)):
        ps.header.frame_id = ["", "map", "odometry_frame", "m", "map", "a_much_longer_frame_name"][k]
        ps.header.stamp.sec = k
        ps.pose = src.pose
    msg.poses = poses
    assert_same(cdr.path_from_bytes(serialize_message(msg)), codec.decode_path(msg))
    # ... and all but the first alike, with a first one of another length
    for ps in poses[1:]:
        ps.header.frame_id = "base"
    assert_same(cdr.path_from_bytes(serialize_message(msg)), codec.decode_path(msg))
    # a long path (read at once when its poses share a layout) with one odd pose in the middle
    long = codec.encode_path(np.arange(40.0).reshape(20, 2), 5)
    odd = PoseStamped(header=long.poses[9].header, pose=long.poses[9].pose)
    odd.header = type(odd.header)(frame_id="a_longer_frame", stamp=odd.header.stamp)
    long.poses = [*long.poses[:9], odd, *long.poses[10:]]
    for m in (long, codec.encode_path(np.arange(40.0).reshape(20, 2), 5)):
        assert_same(cdr.path_from_bytes(serialize_message(m)), codec.decode_path(m))


def test_odom_scan_pose_and_command_bytes_match_rclpy_both_ways():
    rng = np.random.default_rng(3)
    for _ in range(50):
        obs = random_obs(rng)
        scan_time = float(rng.uniform(0, 0.2))
        cases = [
            (cdr.odom_bytes(obs), codec.encode_odom(obs), Odometry, cdr.odom_from_bytes, codec.decode_odom),
            (cdr.scan_bytes(obs, scan_time), codec.encode_scan(obs, scan_time), LaserScan, cdr.scan_from_bytes,
             codec.decode_scan),
            (cdr.pose_bytes(obs.pose, obs.stamp), codec.encode_pose(obs.pose, obs.stamp), PoseStamped,
             cdr.pose_from_bytes, codec.decode_pose),
            (cdr.pose_bytes(obs.goal, obs.stamp), codec.encode_goal(obs.goal, obs.stamp), PoseStamped,
             cdr.pose_from_bytes, codec.decode_pose),
            (cdr.command_bytes(*obs.velocity, obs.stamp), codec.encode_command(*obs.velocity, obs.stamp), TwistStamped,
             cdr.command_from_bytes, codec.decode_command),
        ]
        for data, msg, msg_type, read, decode in cases:
            assert deserialize_message(data, msg_type) == msg
            assert_same(read(serialize_message(msg)), decode(msg))
            assert_same(read(data), decode(msg))


def test_readers_take_what_other_publishers_fill_in():
    odom = Odometry()
    odom.header.frame_id, odom.child_frame_id = "map", "a_robot/base_footprint"
    odom.pose.pose.orientation.w = 1.0
    odom.pose.covariance = list(np.arange(36.0))
    odom.twist.twist.linear.x, odom.twist.covariance = 0.5, list(np.arange(36.0) + 1)
    assert_same(cdr.odom_from_bytes(serialize_message(odom)), codec.decode_odom(odom))
    scan = LaserScan()
    scan.header.frame_id, scan.angle_increment, scan.range_max = "base_link", 0.5, 3.0
    scan.ranges, scan.intensities = [1.0, 2.0, float("inf")], [7.0, 8.0, 9.0]
    assert_same(cdr.scan_from_bytes(serialize_message(scan)), codec.decode_scan(scan))


@pytest.mark.parametrize("make, read", [
    (lambda: cdr.path_bytes(np.ones((4, 2)), 5), cdr.path_from_bytes),
    (lambda: cdr.odom_bytes(random_obs(np.random.default_rng(0))), cdr.odom_from_bytes),
    (lambda: cdr.scan_bytes(random_obs(np.random.default_rng(0), beams=8)), cdr.scan_from_bytes),
    (lambda: cdr.pose_bytes([1.0, 2.0], 5), cdr.pose_from_bytes),
    (lambda: cdr.command_bytes(0.1, 0.2, 5), cdr.command_from_bytes),
])
def test_truncated_or_garbled_bytes_fail_with_a_message_error(make, read):
    data = make()
    for cut in range(len(data)):
        with pytest.raises(MessageError):
            read(data[:cut])
    with pytest.raises(MessageError, match="bytes"):
        read("not bytes")
    garbled = bytearray(data)
    garbled[4:16] = b"\xff" * 12  # stamp and frame length
    with pytest.raises(MessageError):
        read(bytes(garbled))


def test_readers_apply_the_codecs_checks():
    with pytest.raises(MessageError, match="frame_id 'odom'"):
        cdr.path_from_bytes(cdr.path_bytes(np.ones((2, 2)), 5, frame_id="odom"))
    with pytest.raises(MessageError, match="non-finite"):
        cdr.path_from_bytes(serialize_message(_path_with_nan()))
    with pytest.raises(MessageError, match="frame_id 'base_link'"):
        cdr.pose_from_bytes(cdr.pose_bytes([1.0, 2.0], 5, frame_id="base_link"), "subgoal")
    with pytest.raises(MessageError, match="not finite"):
        cdr.command_from_bytes(cdr.command_bytes(float("nan"), 0.0, 5))
    bad = bytearray(cdr.pose_bytes([1.0, 2.0], 5))
    bad[12:16] = b"\x04\x00\x00\x00"
    bad[16:20] = b"\xff\xfe\x00\x00"
    with pytest.raises(MessageError):
        cdr.pose_from_bytes(bytes(bad))
    with pytest.raises(MessageError, match="sequence of"):
        cdr.path_from_bytes(cdr.path_bytes(np.zeros((0, 2)), 5)[:-4] + b"\xff\xff\xff\x0f")


def _path_with_nan():
    msg = codec.encode_path(np.ones((3, 2)), 5)
    poses = [PoseStamped(header=msg.header, pose=p.pose) for p in msg.poses]
    poses[1].pose.position.y = float("nan")
    msg.poses = poses
    return msg


def test_other_encapsulations_go_through_rclpy():
    import struct
    body = struct.pack(">iI", 1, 7) + struct.pack(">I", 10) + b"base_link\x00"
    body += bytes(-len(body) % 8) + struct.pack(">6d", 0.25, 0.0, 0.0, 0.0, 0.0, -1.5)
    big_endian = b"\x00\x00\x00\x00" + body
    assert cdr.command_from_bytes(big_endian) == (0.25, -1.5, 1_000_000_007)
    with pytest.raises(MessageError):
        cdr.command_from_bytes(big_endian[:20])


def test_clock_bytes_are_the_serialized_clock():
    from rosgraph_msgs.msg import Clock
    for stamp in (0, 1, 1_500_000_007, 2**31 * 10**9 - 1):
        data = cdr.clock_bytes(stamp)
        assert deserialize_message(data, Clock) == codec.encode_clock(stamp)
        assert cdr.stamp_of(data, "clock") == stamp
    with pytest.raises(MessageError):
        cdr.clock_bytes(-1)


def test_stamp_of_reads_the_header_stamp():
    assert cdr.stamp_of(cdr.scan_bytes(random_obs(np.random.default_rng(1))), "LaserScan") > 0
    assert cdr.stamp_of(cdr.command_bytes(0.0, 0.0, 1_500_000_007), "cmd_vel") == 1_500_000_007
    with pytest.raises(MessageError):
        cdr.stamp_of(b"\x00\x01\x00\x00\x01", "cmd_vel")
