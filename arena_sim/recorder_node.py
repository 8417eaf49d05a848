"""The recorder node ``recorder``: the contract's topics -> one rosbag2 directory (MCAP).

    python -m arena_sim.recorder_node --ros-args -p bag:=results/bags/run1

Subscribes each topic of ``topics`` in raw form (the CDR bytes, never deserialized) with the
topic's own QoS, latched ones included, and writes every message at its sim stamp
(``arena_sim.bag``). Every ``episode_end`` and the ``suite_end`` event close a chunk and flush
it, so a recording cut by kill -9 keeps its finished episodes. SIGINT/SIGTERM close the bag
(``metadata.yaml`` written); the launcher stops it after the suite like every node.

Parameters (``RecorderParams``, params/recorder.yaml): bag (the directory to create; it
must not exist), topics (a subset of ``arena_sim.bag.RECORD_TOPICS``).
"""
from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

from rclpy.node import Node

from arena_sim import codec
from arena_sim.bag import RECORD_TOPICS, BagWriter
from arena_sim.node_toolkit import core_parameters, core_source, errors_named, node_params_file, run_node
from arena_sim.params import PARAMS_DIR, load_params, param

NODE_NAME = "recorder"
PARAMS_FILE = PARAMS_DIR / "recorder.yaml"


@dataclass(frozen=True)
class RecorderParams:
    bag: str = param("results/bags/run", help="rosbag2 directory to create (must not exist)")
    topics: list = param(list(RECORD_TOPICS), help="topics to record (of the contract's)")

    def __post_init__(self):
        if not self.bag:
            raise ValueError("key 'bag' must name a directory")
        unknown = [t for t in self.topics if t not in RECORD_TOPICS]
        if unknown or not self.topics:
            raise ValueError(f"key 'topics' must list topics of {', '.join(RECORD_TOPICS)}"
                             + (f"; unknown: {', '.join(map(str, unknown))}" if unknown else ""))
        if Path(self.bag).exists():
            raise ValueError(f"key 'bag': {self.bag} exists already (a bag is never overwritten)")


def read_parameters(node, cli_args=None) -> RecorderParams:
    """The recorder's parameters, validated (``node``: the node or bringup's ``FileParameters``)."""
    path = node_params_file(NODE_NAME, PARAMS_FILE, cli_args)
    overrides = core_parameters(node, ())
    with errors_named(path, core_source(path, NODE_NAME, overrides)):
        return load_params(RecorderParams, path, NODE_NAME, overrides)


class RecorderNode(Node):
    """See the module docstring. ``writer.counts``: messages written per topic."""

    def __init__(self, **node_kwargs):
        node_kwargs.setdefault("automatically_declare_parameters_from_overrides", True)
        super().__init__(NODE_NAME, **node_kwargs)
        self.params = read_parameters(self, node_kwargs.get("cli_args"))
        self.writer = BagWriter(Path(self.params.bag), self.params.topics)  # a BagError: one line, exit 2
        for topic in self.writer.topics:
            self.create_subscription(codec.TOPICS[topic].msg_type, topic,
                                     lambda raw, t=topic: self._on_message(t, raw), codec.qos_for(topic), raw=True)
        self.get_logger().info(f"recording {', '.join(self.writer.topics)} to {self.params.bag}/")

    def _on_message(self, topic: str, raw: bytes) -> None:
        self.writer.write(topic, raw)
        if topic == "/arena/events" and (b'"episode_end"' in raw or b'"suite_end"' in raw):
            self.writer.checkpoint()

    def destroy_node(self):
        self.writer.close()
        counts = ", ".join(f"{t} {n}" for t, n in self.writer.counts.items())
        self.get_logger().info(f"bag closed: {self.params.bag}/ ({counts})")
        return super().destroy_node()


def main(argv: list[str] | None = None) -> int:
    return run_node(RecorderNode, argv)


if __name__ == "__main__":
    sys.exit(main())
