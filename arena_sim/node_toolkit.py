"""What every arena node shares (base layer: rclpy, the codec and the parameter loader, nothing
of the simulator or above it).

- parameters: ``node_params_file`` (the ``--params-file`` holding a node's section, else its
  shipped file), ``core_parameters`` (the node's parameters that belong to its core),
  ``node_parameter`` (a node-only key, type-checked), ``params_source`` / ``core_source`` /
  ``errors_named`` (error messages that name where a value came from), ``FileParameters``
  (the same readers run on parameter files, before a node exists);
- per-step topics without rclpy's default QoS event handlers (``step_subscription``,
  ``step_publisher``); ``unmatched_publishers`` / ``answer_not_ready``, the readiness a node
  reports through its reset;
- ``LockstepAnswers``: the bookkeeping of a node that answers each lockstep stamp once;
- ``run_node``: EventsExecutor polling, SIGINT/SIGTERM, exit codes and a clean shutdown.
"""
from __future__ import annotations

import array
import os
import signal
import sys
from collections import OrderedDict
from contextlib import contextmanager
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Iterable

import rclpy
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from arena_sim import codec
from arena_sim.errors import ArenaError, ConfigError, one_line
from arena_sim.params import node_section, read_yaml

# Parameters rclpy declares itself; never passed to a core.
ROS_PARAMS = ("use_sim_time", "start_type_description_service")
PUBLICATION_MODE_ENV = "RMW_FASTRTPS_PUBLICATION_MODE"


# --- parameters shared by the arena nodes ----------------------------------------------
def params_files(cli_args: Iterable[str] | None = None, argv: Iterable[str] | None = None) -> list[str]:
    """The ``--params-file`` paths given on the command line (``argv``, default the process
    arguments, then ``cli_args``)."""
    args = list(sys.argv if argv is None else argv) + list(cli_args or [])
    return [args[i + 1] for i, a in enumerate(args[:-1]) if a == "--params-file"]


def node_params_file(node_name: str, default: Path, cli_args: Iterable[str] | None = None) -> Path:
    """The last ``--params-file`` with a section for ``node_name``, else ``default``.

    The core's defaults come from that file and the node's parameters go on top, so a node
    started with the file headless mode reads sees exactly what headless mode sees.
    """
    for f in reversed(params_files(cli_args)):
        data = read_yaml(f, "parameter file")
        if isinstance(data, dict) and node_name in data:
            return Path(f)
    return default


def params_source(node_name: str, cli_args: Iterable[str] | None = None) -> str:
    """How error messages name where a node's parameters came from."""
    files = params_files(cli_args)
    return files[-1] if files else f"{node_name} parameters"


def core_source(path: Path, node_name: str, overrides: dict) -> str:
    """How errors name a core's parameters: the file, plus the ``-p`` keys that differ from it
    (rclpy hands the file's own keys over as parameters too)."""
    try:
        in_file = node_section(path, node_name) if Path(path).is_file() else {}
    except ConfigError:
        in_file = {}
    extra = sorted(k for k, v in overrides.items() if k not in in_file or in_file[k] != v)
    return str(path) + (f" with -p {', '.join(extra)}" if extra else "")


@contextmanager
def errors_named(path: Path, source: str):
    """Re-raise a ConfigError that names ``path`` as naming ``source`` instead."""
    try:
        yield
    except ConfigError as e:
        msg = str(e)
        raise ConfigError(source + msg[len(str(path)):] if msg.startswith(str(path)) else msg) from None


class FileParameters:
    """A node's parameters as rclpy hands them over (its sections of the ``--params-file``s in
    order, then the ``-p`` values), without a node: it answers the four calls the parameter
    readers make, so bringup checks every file and override with the nodes' own readers
    before any node starts."""

    def __init__(self, node_name: str, files: Iterable[str | Path], values: dict):
        sources = [(str(f), node_section(f, node_name)) for f in files
                   if isinstance(data := read_yaml(f, "parameter file"), dict) and node_name in data]
        merged: dict[str, Any] = {}
        for where, section in sources + [(f"{node_name} -p", values)]:
            for key, value in section.items():
                if isinstance(value, (list, tuple)) and not value:  # rclpy cannot declare it (no type)
                    raise ConfigError(f"{where}: key '{key}' is an empty list, which a ROS 2 parameter cannot "
                                      "type (omit the key instead)")
            merged.update(section)
        self._values = merged

    def has_parameter(self, name: str) -> bool:
        return name in self._values

    def declare_parameter(self, name: str, value: Any) -> None:
        self._values.setdefault(name, value)

    def get_parameter(self, name: str) -> SimpleNamespace:
        return SimpleNamespace(value=self._values[name])

    def get_parameters_by_prefix(self, prefix: str) -> dict[str, SimpleNamespace]:
        return {k: SimpleNamespace(value=v) for k, v in self._values.items() if k.startswith(prefix)}


def _plain(value: Any) -> Any:
    # rclpy hands array parameters over as array.array; the dataclass loader wants lists.
    return list(value) if isinstance(value, (array.array, tuple)) else value


def node_parameter(node: Node, name: str, default: Any, source: str) -> Any:
    """Declare (if not yet) and read a node-only parameter; ConfigError if its type is wrong."""
    if not node.has_parameter(name):
        node.declare_parameter(name, default)
    value = _plain(node.get_parameter(name).value)
    if value is None:
        return default
    ok = isinstance(value, type(default)) and not (isinstance(value, bool) and not isinstance(default, bool))
    if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
        value, ok = float(value), True
    if not ok:
        raise ConfigError(f"{source}: key '{name}' = {value!r} must be of type {type(default).__name__}")
    return value


def core_parameters(node: Node, node_keys: Iterable[str]) -> dict:
    """The node's parameters that belong to its core: all but rclpy's own and ``node_keys``."""
    skip = set(ROS_PARAMS) | set(node_keys)
    return {name: _plain(p.value) for name, p in node.get_parameters_by_prefix("").items()
            if name not in skip and not name.startswith("qos_overrides.")}


# --- per-step topics --------------------------------------------------------------------
def step_subscription(node: Node, topic: str, callback, raw: bool = False):
    """Subscribe a per-step topic of the table (QoS from the codec) without rclpy's default QoS
    event handlers: each handler is a waitable that every executor wake-up walks, about a
    third of a message's executor cost here. Both ends use the codec's profiles, so the
    incompatible-QoS warning they would give cannot fire; latched topics keep them.

    ``raw``: the callback gets the serialized bytes (read them with ``arena_sim.cdr``) instead of
    a message that rclpy builds object by object."""
    return node.create_subscription(codec.TOPICS[topic].msg_type, topic, callback, codec.qos_for(topic),
                                    event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False),
                                    raw=raw)


def step_publisher(node: Node, topic: str):
    """Publisher of a per-step topic, without default QoS event handlers (see step_subscription)."""
    return node.create_publisher(codec.TOPICS[topic].msg_type, topic, codec.qos_for(topic),
                                 event_callbacks=PublisherEventCallbacks(use_default_callbacks=False))


NOT_READY = "not ready"  # a reset answer that starts so asks the simulator to call again


def _can_match(offered, requested) -> bool:
    """Reliability and durability compatible (the two policies arena's profiles set; rclpy's
    qos_check_compatible misreads the infinite deadline that the graph reports for others)."""
    if requested.reliability == ReliabilityPolicy.RELIABLE and offered.reliability != ReliabilityPolicy.RELIABLE:
        return False
    return not (requested.durability == DurabilityPolicy.TRANSIENT_LOCAL
                and offered.durability != DurabilityPolicy.TRANSIENT_LOCAL)


def unmatched_publishers(node: Node, publishers: Iterable) -> list[str]:
    """What keeps ``publishers`` from reaching every subscription the graph lists on their
    topics (compatible ones only: an incompatible one never matches), e.g.
    ``"/arena/events: 1 of 2 subscriptions matched"``; empty when all are matched.

    The simulator starts a suite once its own publishers are matched; this is the same check
    for another node's, answered through its reset service. Without it a first episode can
    end before a late-matched subscriber (the evaluator) receives what was published in it."""
    missing = []
    for pub in publishers:
        need = sum(1 for info in node.get_subscriptions_info_by_topic(pub.topic_name)
                   if _can_match(pub.qos_profile, info.qos_profile))
        have = pub.get_subscription_count()
        if have < need:
            missing.append(f"{pub.topic_name}: {have} of {need} subscriptions matched")
    return missing


def answer_not_ready(node: Node, publishers: Iterable, response) -> bool:
    """Fill a reset service's ``response`` with "not ready: ..." while ``publishers`` miss a
    subscription (``unmatched_publishers``); returns whether it did, i.e. whether the reset
    must wait for the simulator's next call."""
    unmatched = unmatched_publishers(node, publishers)
    if unmatched:
        response.success, response.message = False, f"{NOT_READY}: {'; '.join(unmatched)}"
    return bool(unmatched)


# --- lockstep answers -------------------------------------------------------------------
class LockstepAnswers:
    """What a node that answers each lockstep stamp once keeps (ARCHITECTURE.md, "Time and
    lockstep"): the answers it sent, for a duplicate of their stamp; the stale cut-off (stamps up
    to ``floor`` are answered, or belong to an episode before the last reset); the newest stamp
    seen; and the stamp the current goal applies from.

    Per incoming stamp: ``cached(stamp)`` (re-send it), else skip it if ``stale(stamp)``, else
    ``seen(stamp)``; once answered, ``answered(stamp, answer)``. ``reset()`` at an episode reset.
    """

    def __init__(self, cache_size: int):
        self.cache_size = max(1, int(cache_size))
        self.floor = -1  # stamps <= floor are stale
        self.newest = -1  # newest stamp seen
        self.goal_stamp = 0  # the current goal applies from this stamp on
        self._sent: OrderedDict[int, Any] = OrderedDict()  # stamp -> answer, the newest cache_size

    def cached(self, stamp: int) -> Any:
        """The answer sent for ``stamp`` (None if none is kept)."""
        return self._sent.get(stamp)

    def stale(self, stamp: int) -> bool:
        """Answered already, from before the last reset, or older than the current goal."""
        return stamp <= self.floor or stamp < self.goal_stamp

    def seen(self, stamp: int) -> None:
        self.newest = max(self.newest, stamp)

    def answered(self, stamp: int, answer: Any) -> None:
        """Keep ``answer`` for duplicates of ``stamp``; every stamp up to it is stale from now on."""
        self._sent[stamp] = answer
        while len(self._sent) > self.cache_size:
            self._sent.popitem(last=False)
        self.floor = max(self.floor, stamp)

    def reset(self) -> None:
        """A new episode: whatever arrives later stamped up to the newest stamp seen belongs to
        the old one (a new episode's stamps continue after the last one); no goal yet."""
        self.floor = max(self.floor, self.newest)
        self._sent.clear()
        self.goal_stamp = 0


POLL_S = 0.1  # spin_once timeout: how soon a stop signal is seen when no message comes


def make_executor(kind: str, context=None):
    """``events``: rclpy's C++ EventsExecutor (2-4x less executor time per lockstep message, about
    twice the lockstep rate of ``single``); ``single``: the SingleThreadedExecutor."""
    if kind == "events":
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


def run_node(make_node, argv: list[str] | None = None, executor="events", done=None, finish=None) -> int:
    """Spin the node ``make_node()`` until SIGINT / SIGTERM (or ``done(node)``); the exit code is
    2 for an ArenaError at start, else ``finish(node)`` (default 0).

    ``executor``: ``events`` (rclpy's C++ EventsExecutor, 2-4x less executor time per lockstep
    message than ``single``, the SingleThreadedExecutor), or a function of the node that
    returns one of them (the simulator reads it from its parameters). ``done(node)``: stop
    spinning once it is true (the simulator: its suite is over). ``finish(node)`` runs after
    the loop, however it ended, and returns the exit code.

    EventsExecutor.spin() and spin_until_future_complete() never return in this rclpy and
    rclpy's signal handlers do not stop it, so the node installs its own SIGINT/SIGTERM
    handlers (a signal only sets a flag, no KeyboardInterrupt inside a callback, and it also
    overrides the SIGINT a non-interactive shell's child inherits as ignored) and polls
    spin_once: a signal stops the node within ``POLL_S``.
    """
    stop: list[int] = []
    for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):  # SIGHUP: a closed terminal
        signal.signal(s, lambda signum, _frame: stop.append(signum))
    # Fast DDS sends in the publishing thread instead of waking a sender thread: in lockstep
    # this nearly halves the CPU per step (bench/lockstep.py). Read when rclpy initialises;
    # the launcher sets it too, here for nodes started by hand.
    os.environ.setdefault(PUBLICATION_MODE_ENV, "SYNCHRONOUS")
    rclpy.init(args=sys.argv if argv is None else argv, signal_handler_options=SignalHandlerOptions.NO)
    node = spinner = None
    rc = 0
    try:
        node = make_node()
        spinner = make_executor(executor if isinstance(executor, str) else executor(node))
        spinner.add_node(node)
        context = node.context
        while not stop and context.ok() and not (done is not None and done(node)):
            spinner.spin_once(timeout_sec=POLL_S)
        if finish is not None:
            rc = finish(node)
    except ArenaError as e:
        print(f"error: {one_line(e)}", file=sys.stderr)
        rc = 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if spinner is not None:
            spinner.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return rc
