"""``python -m arena_sim.topic list|echo|hz``: inspect topics (the ros2 CLI is not packaged).

  list [-t]                      topic names (and types) seen in the graph
  echo TOPIC [--once] [--no-arr] print each message as YAML, separated by ``---``
  hz TOPIC [--window N]          print the receive rate once a second (wall clock)

``--domain-id`` selects the ROS domain (default: $ROS_DOMAIN_ID, else 0); discovery stays
on this host (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST) unless that variable is set, which
matches the launcher. Topics of ARCHITECTURE.md's table are subscribed with the table's
QoS at once (so latched /map, /goal_pose and the whole /arena/events history arrive);
other topics are subscribed once a publisher is discovered, with QoS adapted to it.
Exit codes: 0 done, 1 timeout without a message, 2 bad arguments.
"""
from __future__ import annotations

import argparse
import array
import importlib
import json
import math
import os
import signal
import sys
import time

from arena_sim.errors import ArenaError, one_line


def resolve_type(type_name: str) -> type:
    """``sensor_msgs/msg/LaserScan`` (or ``sensor_msgs/LaserScan``) -> the message class."""
    parts = type_name.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts):
        raise ArenaError(f"message type '{type_name}' must look like package/msg/Name")
    try:
        return getattr(importlib.import_module(f"{parts[0]}.{parts[1]}"), parts[2])
    except (ImportError, AttributeError):
        raise ArenaError(f"message type '{type_name}' is not installed") from None


def _scalar(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isnan(v):
            return ".nan"
        if math.isinf(v):
            return ".inf" if v > 0 else "-.inf"
        return repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, (bytes, bytearray)):
        return "[" + ", ".join(str(b) for b in v) + "]"
    return json.dumps(str(v))  # a JSON string is a valid YAML double-quoted scalar


def _is_msg(v) -> bool:
    return hasattr(v, "get_fields_and_field_types")


def message_to_yaml(msg, no_arr: bool = False, indent: int = 0) -> str:
    """A message as block YAML, walking ``get_fields_and_field_types`` recursively.

    Arrays of numbers print in flow style on one line; ``no_arr`` replaces them by their
    type and length (as ``ros2 topic echo --no-arr`` does).
    """
    pad = "  " * indent
    lines = []
    for name, type_str in msg.get_fields_and_field_types().items():
        v = getattr(msg, name)
        if _is_msg(v):
            lines.append(f"{pad}{name}:")
            lines.append(message_to_yaml(v, no_arr, indent + 1))
        elif isinstance(v, (list, tuple, array.array, bytes)) or hasattr(v, "tolist"):
            items = v.tolist() if hasattr(v, "tolist") else list(v)
            if no_arr and items:
                lines.append(f"{pad}{name}: '<{type_str}, length: {len(items)}>'")
            elif items and _is_msg(items[0]):
                lines.append(f"{pad}{name}:")
                for item in items:
                    body = message_to_yaml(item, no_arr, indent + 1)
                    # "- " replaces the first two spaces of the item's first line
                    lines.append(f"{pad}- " + body[len(pad) + 2:])
            else:
                lines.append(f"{pad}{name}: [" + ", ".join(_scalar(x) for x in items) + "]")
        else:
            lines.append(f"{pad}{name}: {_scalar(v)}")
    if not lines:
        return f"{pad}{{}}"
    return "\n".join(lines)


class _Tool:
    """One hidden node plus the helpers the sub-commands share."""

    def __init__(self, domain_id: int | None):
        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        self.rclpy = rclpy
        self.ctx = Context()
        kwargs = {"context": self.ctx}
        if domain_id is not None:
            kwargs["domain_id"] = domain_id
        rclpy.init(**kwargs)
        self.node = rclpy.create_node(f"_arena_topic_{os.getpid()}", context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.ctx)

    def spin_for(self, seconds: float):
        end = time.monotonic() + seconds
        while time.monotonic() < end and self.ctx.ok():
            self.executor.spin_once(timeout_sec=min(0.05, max(0.0, end - time.monotonic())))

    def subscribe(self, topic: str, callback, timeout: float | None):
        """Subscribe with the table's type and QoS, or wait for a publisher and adapt to it."""
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        from arena_sim import codec

        if topic in codec.TOPICS:
            t = codec.TOPICS[topic]
            qos = t.qos
            if qos.durability == DurabilityPolicy.TRANSIENT_LOCAL:
                # keep the whole latched history a publisher offers (all events so far)
                qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=qos.reliability,
                                 durability=qos.durability)
            return self.node.create_subscription(t.msg_type, topic, callback, qos, raw=False)
        deadline = None if timeout is None else time.monotonic() + timeout
        warned = False
        while self.ctx.ok():
            infos = self.node.get_publishers_info_by_topic(topic)
            if infos:
                break
            if not warned:
                print(f"waiting for a publisher on {topic} ...", file=sys.stderr)
                warned = True
            if deadline is not None and time.monotonic() > deadline:
                return None
            self.executor.spin_once(timeout_sec=0.05)
        else:
            return None
        msg_type = resolve_type(infos[0].topic_type)
        reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
        latched = all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_ALL if latched else HistoryPolicy.KEEP_LAST, depth=10,
            reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
        return self.node.create_subscription(msg_type, topic, callback, qos)


def cmd_list(tool: _Tool, args) -> int:
    # Discovery has no end marker: collect until the set is stable for 0.3 s (at most --wait).
    end = time.monotonic() + args.wait
    seen, stable_since = None, time.monotonic()
    while time.monotonic() < end:
        tool.spin_for(0.05)
        now = dict(tool.node.get_topic_names_and_types())
        if now != seen:
            seen, stable_since = now, time.monotonic()
        elif seen and time.monotonic() - stable_since > 0.3:
            break
    for name in sorted(seen or {}):
        print(f"{name} [{', '.join(seen[name])}]" if args.show_types else name)
    return 0


def cmd_echo(tool: _Tool, args) -> int:
    got = []

    def on_msg(msg):
        if args.count and len(got) >= args.count:
            return
        got.append(1)
        print(message_to_yaml(msg, no_arr=args.no_arr))
        print("---", flush=True)

    sub = tool.subscribe(args.topic, on_msg, args.timeout)
    want = 1 if args.once else args.count
    deadline = None if args.timeout is None else time.monotonic() + args.timeout
    while sub is not None and tool.ctx.ok() and not (want and len(got) >= want):
        if deadline is not None and time.monotonic() > deadline:
            break
        tool.executor.spin_once(timeout_sec=0.05)
    if not got and args.timeout is not None:
        print(f"no message on {args.topic} within {args.timeout} s", file=sys.stderr)
        return 1
    return 0


def cmd_hz(tool: _Tool, args) -> int:
    import numpy as np

    arrivals: list[float] = []
    sub = tool.subscribe(args.topic, lambda _msg: arrivals.append(time.monotonic()), args.timeout)
    start = time.monotonic()
    last_print = start
    while sub is not None and tool.ctx.ok():
        tool.executor.spin_once(timeout_sec=0.05)
        now = time.monotonic()
        if now - last_print >= 1.0:
            last_print = now
            window = np.diff(arrivals[-(args.window + 1):])
            if window.size:
                print(f"average rate: {1.0 / window.mean():.3f}\n\tmin: {window.min():.4f}s max: {window.max():.4f}s "
                      f"std dev: {window.std():.5f}s window: {window.size + 1}", flush=True)
            elif args.timeout is not None and now - start > args.timeout:
                print(f"no messages on {args.topic} within {args.timeout} s", file=sys.stderr)
                return 1
        if args.duration is not None and now - start >= args.duration:
            break
        if args.count and len(arrivals) >= args.count:
            break
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m arena_sim.topic", description=__doc__.split("\n")[0])
    p.add_argument("--domain-id", type=int, default=None, help="ROS domain id (default: $ROS_DOMAIN_ID or 0)")
    sub = p.add_subparsers(dest="command", required=True)
    ls = sub.add_parser("list", help="list topics")
    ls.add_argument("-t", "--show-types", action="store_true", help="also print each topic's type")
    ls.add_argument("--wait", type=float, default=2.0, help="longest discovery wait [s]")
    echo = sub.add_parser("echo", help="print messages as YAML")
    echo.add_argument("topic")
    echo.add_argument("--once", action="store_true", help="print one message and exit")
    echo.add_argument("--count", type=int, default=0, help="exit after this many messages (0: never)")
    echo.add_argument("--no-arr", action="store_true", help="print array lengths instead of contents")
    echo.add_argument("--timeout", type=float, default=None, help="give up after this many seconds (exit 1)")
    hz = sub.add_parser("hz", help="print the receive rate")
    hz.add_argument("topic")
    hz.add_argument("--window", type=int, default=1000, help="messages in the rate window")
    hz.add_argument("--count", type=int, default=0, help="exit after this many messages (0: never)")
    hz.add_argument("--duration", type=float, default=None, help="exit after this many seconds")
    hz.add_argument("--timeout", type=float, default=None, help="exit 1 if no message within this many seconds")
    # --domain-id also after the command (``topic list --domain-id 7``, as README writes it);
    # SUPPRESS keeps the value given before the command when none is given after it.
    for cmd in (ls, echo, hz):
        cmd.add_argument("--domain-id", type=int, default=argparse.SUPPRESS, help="ROS domain id (as before the command)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.domain_id is not None and not 0 <= args.domain_id <= 232:
        print(f"error: --domain-id {args.domain_id} must be in [0, 232]", file=sys.stderr)
        return 2
    if getattr(args, "topic", "/").startswith("/") is False:
        args.topic = "/" + args.topic
    # Started from a non-interactive shell, SIGINT is inherited as ignored: make Ctrl-C work.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    tool = None
    try:
        tool = _Tool(args.domain_id)
        return {"list": cmd_list, "echo": cmd_echo, "hz": cmd_hz}[args.command](tool, args)
    except ArenaError as e:
        print(f"error: {one_line(e)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 0
    finally:
        if tool is not None:
            try:
                tool.close()
            except Exception:  # shutting down after Ctrl-C: nothing left to report
                pass


if __name__ == "__main__":
    sys.exit(main())
