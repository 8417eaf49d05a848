"""Per-message cost of the lockstep topics: rclpy's message objects against arena_sim.cdr's bytes.

    .venv/bin/python bench/message_codecs.py [--poses 32] [--calls 3000]

For /odom, /scan, /subgoal, /local_plan (a Path of ``--poses`` poses) and /cmd_vel, in one process:
- rclpy: build the message with the codec and serialize it (what publishing a message costs in
  Python, before DDS), and deserialize it into message objects and decode it (what a node that
  takes the message type pays);
- cdr: write the bytes, and read them back.
Each is the mean of ``--calls`` calls after a warm-up call; the ratio is rclpy / cdr. Last line:
``RESULT path_read_speedup=<x> x`` (the Path: deserialize + decode against reading the bytes).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from arena_sim import cdr, codec  # noqa: E402
from arena_sim.types import Observation  # noqa: E402


def mean_us(fn, calls: int) -> float:
    fn()
    t0 = time.perf_counter()
    for _ in range(calls):
        fn()
    return (time.perf_counter() - t0) / calls * 1e6


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--poses", type=int, default=32, help="poses of the local plan (default 32)")
    ap.add_argument("--calls", type=int, default=3000)
    args = ap.parse_args()
    scan = np.linspace(0.2, 3.4, 360).astype(np.float32)
    scan[::7] = np.inf
    obs = Observation(stamp=12_345_678_901, pose=np.array([3.25, 4.5, 2.9]), velocity=np.array([0.21, -0.7]),
                      scan=scan, angle_min=-math.pi, angle_increment=2 * math.pi / 360, range_max=3.5,
                      goal=np.array([20.0, 7.5]), range_min=0.12)
    path = np.c_[np.linspace(3.25, 4.8, args.poses), np.linspace(4.5, 4.2, args.poses)]
    t = obs.stamp
    cases = [
        ("/odom", lambda: codec.encode_odom(obs), codec.decode_odom, lambda: cdr.odom_bytes(obs), cdr.odom_from_bytes),
        ("/scan", lambda: codec.encode_scan(obs, 0.1), codec.decode_scan, lambda: cdr.scan_bytes(obs, 0.1),
         cdr.scan_from_bytes),
        ("/subgoal", lambda: codec.encode_subgoal([4.8, 4.2], t), codec.decode_pose,
         lambda: cdr.pose_bytes([4.8, 4.2], t), cdr.pose_from_bytes),
        (f"/local_plan ({args.poses} poses)", lambda: codec.encode_path(path, t), codec.decode_path,
         lambda: cdr.path_bytes(path, t), cdr.path_from_bytes),
        ("/cmd_vel", lambda: codec.encode_command(0.2, -0.4, t), codec.decode_command,
         lambda: cdr.command_bytes(0.2, -0.4, t), cdr.command_from_bytes),
    ]
    print("| topic | rclpy build + serialize [us] | cdr write [us] | x | rclpy deserialize + decode [us] "
          "| cdr read [us] | x |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    path_ratio = float("nan")
    for name, build, decode, write, read in cases:
        msg = build()
        data = serialize_message(msg)
        msg_type = type(msg)
        w_msg = mean_us(lambda: serialize_message(build()), args.calls)
        w_cdr = mean_us(write, args.calls)
        r_msg = mean_us(lambda: decode(deserialize_message(data, msg_type)), args.calls)
        r_cdr = mean_us(lambda: read(data), args.calls)
        if name.startswith("/local_plan"):
            path_ratio = r_msg / r_cdr
        print(f"| {name} | {w_msg:.1f} | {w_cdr:.1f} | {w_msg / w_cdr:.1f} | {r_msg:.1f} | {r_cdr:.1f} "
              f"| {r_msg / r_cdr:.1f} |", flush=True)
    print(f"RESULT path_read_speedup={path_ratio:.1f} x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
