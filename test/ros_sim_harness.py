"""In-process ROS harness for the simulator-node, topic-tool and launcher tests (not a test file).

``Harness`` owns a fresh Context on its own ROS_DOMAIN_ID and one executor thread;
``close()`` shuts the executor down, joins the thread, destroys the nodes and the context.
``Peer`` records what it hears, can answer /odom with /cmd_vel (a scripted local planner)
and offers a ``~/reset`` Trigger service that logs its calls.
"""
from __future__ import annotations

import itertools
import os
import random
import threading
import time
from pathlib import Path
from typing import Callable

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger

from arena_sim import codec
from arena_sim.node_toolkit import NOT_READY

_counter = itertools.count()

SHORT_SCENARIO = """\
name: short_straight
start: [5.0, 5.0, 0.0]
goal: [6.5, 5.0]
obstacles: []
"""


def fresh_domain_id() -> int:
    """A domain id in [1, 100] unlikely to be shared with a test running beside this one."""
    rng = random.Random(os.getpid() * 7919 + next(_counter) * 104729 + time.time_ns())
    return rng.randrange(1, 101)


def wait_for(cond: Callable[[], bool], timeout: float = 30.0, what: str = "condition") -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.005)


def short_scenario(tmp_path: Path) -> Path:
    path = tmp_path / "short.yaml"
    path.write_text(SHORT_SCENARIO)
    return path


class Harness:
    def __init__(self, domain_id: int | None = None):
        self.domain_id = fresh_domain_id() if domain_id is None else domain_id
        self.context = Context()
        rclpy.init(context=self.context, domain_id=self.domain_id)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes: list[Node] = []
        self.errors: list[BaseException] = []
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        while self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception as e:  # noqa: BLE001 - a callback raised, or shutdown under way
                if not self.context.ok():
                    return
                self.errors.append(e)

    def add(self, node: Node) -> Node:
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def close(self):
        self.executor.shutdown(timeout_sec=2.0)
        rclpy.try_shutdown(context=self.context)
        self._thread.join(timeout=5.0)
        for n in self.nodes:
            n.destroy_node()
        assert not self._thread.is_alive()


def sim_node(h: Harness, **params):
    """A SimulatorNode in the harness with ``params`` as ROS parameter overrides."""
    from arena_sim.node import SimulatorNode

    overrides = [Parameter(k, value=v) for k, v in params.items()]
    return h.add(SimulatorNode(argv=[], context=h.context, parameter_overrides=overrides))


class Peer(Node):
    """Listens on ``listen`` topics; with ``command=(v, w)`` answers each /odom(t_k) with /cmd_vel(t_k).

    ``answer(odom) -> bool`` may veto an answer (e.g. to stay silent). ``reset_calls`` logs
    the times of calls to its ``~/reset`` service, whose first ``not_ready`` calls answer
    "not ready: ..." (as a node whose publishers are not matched yet); ``timeline`` logs ('reset'|'goal'|'odom', value).
    """

    def __init__(self, context: Context, name: str = "peer", listen=("/odom", "/scan", "/arena/events"),
                 command: tuple[float, float] | None = None, answer: Callable | None = None,
                 reset_service: bool = False, not_ready: int = 0):
        super().__init__(name, context=context)
        self.received: dict[str, list] = {t: [] for t in listen}
        self.timeline: list[tuple[str, object]] = []
        self.command, self.answer = command, answer
        self.cmd_pub = self.create_publisher(codec.TOPICS["/cmd_vel"].msg_type, "/cmd_vel", codec.qos_for("/cmd_vel"))
        self._lock = threading.Lock()
        for topic in listen:
            self.create_subscription(codec.TOPICS[topic].msg_type, topic, lambda m, t=topic: self._on(t, m),
                                     codec.qos_for(topic))
        if command is not None and "/odom" not in listen:
            raise ValueError("a commanding peer must listen to /odom")
        self.reset_calls: list[float] = []
        self.not_ready = not_ready
        if reset_service:
            self.create_service(Trigger, "~/reset", self._on_reset)

    def _on(self, topic, msg):
        with self._lock:
            self.received[topic].append(msg)
            if topic == "/odom":
                self.timeline.append(("odom", codec.time_to_stamp(msg.header.stamp)))
            elif topic == "/goal_pose":
                self.timeline.append(("goal", codec.decode_goal(msg).tolist()))
        if topic == "/odom" and self.command is not None and (self.answer is None or self.answer(msg)):
            self.cmd_pub.publish(codec.encode_command(*self.command, codec.time_to_stamp(msg.header.stamp)))

    def _on_reset(self, _request, response):
        with self._lock:
            self.reset_calls.append(time.monotonic())
            self.timeline.append(("reset", len(self.reset_calls)))
            ready = len(self.reset_calls) > self.not_ready
        response.success = ready
        response.message = "" if ready else f"{NOT_READY}: /arena/events: 0 of 1 subscriptions matched"
        return response

    def events(self) -> list[dict]:
        with self._lock:
            return [codec.decode_event(m) for m in self.received.get("/arena/events", [])]

    def got(self, topic: str) -> list:
        with self._lock:
            return list(self.received[topic])
