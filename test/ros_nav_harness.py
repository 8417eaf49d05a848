"""In-process ROS harness for the navigation node tests (helper module, not a test file).

Each ``RosHarness`` owns a fresh ``Context`` on its own ``ROS_DOMAIN_ID`` and one
SingleThreadedExecutor spinning in a thread; ``close()`` shuts the executor down, joins the
thread, destroys the nodes and shuts the context down (a thread left spinning makes the
interpreter abort at exit). A ``Probe`` node publishes scripted inputs and records what the
node under test sends.
"""
from __future__ import annotations

import itertools
import os
import random
import threading
import time

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from arena_sim import codec
from ros_sim_harness import wait_for  # noqa: F401  (the navigation tests import it from here)

_counter = itertools.count()


def fresh_domain_id() -> int:
    """A domain id in [120, 230) unlikely to be shared with a test running beside this one."""
    rng = random.Random(os.getpid() * 1000 + next(_counter) + int(time.time() * 1e3))
    return rng.randrange(120, 230)


class RosHarness:
    def __init__(self):
        self.domain_id = fresh_domain_id()
        self.context = Context()
        rclpy.init(context=self.context, domain_id=self.domain_id)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes: list[Node] = []
        self._thread: threading.Thread | None = None
        self.error: Exception | None = None
        self._closing = False

    def add(self, node: Node) -> Node:
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def start(self) -> None:
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        try:
            self.executor.spin()
        except Exception as e:  # a callback raised: the test fails at close()
            if not self._closing:
                self.error = e

    def close(self) -> None:
        """Tear down; re-raises an exception a node's callback raised while spinning."""
        self._closing = True
        self.executor.shutdown(timeout_sec=2.0)
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        for n in self.nodes:
            n.destroy_node()
        rclpy.try_shutdown(context=self.context)
        if self.error is not None:
            raise AssertionError(f"a node callback raised: {self.error!r}") from self.error


class Probe(Node):
    """Scripted peer: ``pub(topic, msg)`` on any topic of the table, records received messages."""

    def __init__(self, context: Context, listen: tuple[str, ...] = (), extra_topics: dict | None = None):
        super().__init__("probe", context=context)
        self.topics = dict(codec.TOPICS)
        self.topics.update(extra_topics or {})  # name -> codec.Topic, for topics outside the table
        self.pubs = {}
        self.received: dict[str, list] = {t: [] for t in listen}
        for topic in listen:
            self.create_subscription(self.topics[topic].msg_type, topic,
                                     lambda m, t=topic: self.received[t].append(m), self.topics[topic].qos)

    def publisher(self, topic: str):
        if topic not in self.pubs:
            self.pubs[topic] = self.create_publisher(self.topics[topic].msg_type, topic, self.topics[topic].qos)
        return self.pubs[topic]

    def pub(self, topic: str, msg) -> None:
        self.publisher(topic).publish(msg)

    def wait_matched(self, topics: tuple[str, ...], timeout: float = 30.0) -> None:
        for t in topics:
            wait_for(lambda t=t: self.publisher(t).get_subscription_count() > 0, timeout, f"a subscriber on {t}")
        for t in self.received:
            wait_for(lambda t=t: self.count_publishers(t) > 0, timeout, f"a publisher on {t}")

    def call(self, srv_type, name: str, request, timeout: float = 30.0, resend_s: float = 2.0):
        """Call a service from the test thread (the executor thread delivers the answer).

        A request sent while the server has not yet matched our response reader gets no
        answer (DDS discovery is per endpoint): like the simulator, re-send after ``resend_s``.
        """
        cli = self.create_client(srv_type, name)
        try:
            if not cli.wait_for_service(timeout_sec=timeout):
                raise AssertionError(f"service {name} not available")
            deadline = time.monotonic() + timeout
            while True:
                fut = cli.call_async(request)
                try:
                    wait_for(fut.done, min(resend_s, max(0.0, deadline - time.monotonic())), f"an answer from {name}")
                    return fut.result()
                except AssertionError:
                    cli.remove_pending_request(fut)
                    if time.monotonic() > deadline:
                        raise
        finally:
            self.destroy_client(cli)
