"""Headless recordings: the messages ``run_episode`` taps, into the same rosbag2 (MCAP) bags the
ROS graph's recorder writes (``arena_sim.bag``), under OUT/bags/.

One bag per run (``--record``), named like the cell (``dwa_office_o10_v0.2_s1``), or one per
listed episode (``--record-episodes 3,7``: ``..._ep3``, ``..._ep7``). Each bag opens with what
the simulator node publishes when it starts (/map and /clock at the current sim stamp).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Iterable

from arena_sim.bag import BAG_DIR, RECORD_TOPICS, BagWriter, free_bag_path
from arena_sim.errors import ConfigError


def parse_episodes(text: str, episodes: int) -> frozenset[int]:
    """``--record-episodes 3,7`` -> {3, 7}; each an index below ``episodes``."""
    try:
        picked = frozenset(int(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise ConfigError(f"--record-episodes {text!r}: a comma-separated list of episode indices, e.g. 3,7") from None
    bad = sorted(k for k in picked if not 0 <= k < episodes)
    if bad or not picked:
        raise ConfigError(f"--record-episodes {text!r}: indices must lie in 0..{episodes - 1}"
                          + (f" (not {', '.join(map(str, bad))})" if bad else ""))
    return picked


class HeadlessRecording:
    """``tap(episode)`` gives the callable for ``run_episode(tap=...)`` (None: not recorded);
    ``episode_done(episode)`` makes that episode durable; ``finish(n, stamp)`` adds the
    ``suite_end`` event and closes; ``close()`` (an interrupted run) only writes the metadata."""

    def __init__(self, out_dir: Path, slug: str, world, topics: Iterable[str] = RECORD_TOPICS,
                 episodes: frozenset[int] | None = None):
        from arena_sim import codec
        self._codec = codec
        self.parent, self.slug, self.world = Path(out_dir) / BAG_DIR, slug, world
        self.topics, self.episodes = tuple(topics), episodes
        self.paths: list[Path] = []
        self._writer: BagWriter | None = None

    def _open(self, name: str, stamp: int) -> BagWriter:
        path = free_bag_path(self.parent, name)
        writer = BagWriter(path, self.topics)
        writer.write_message("/map", self._codec.encode_map(self.world, stamp))
        writer.write_message("/clock", self._codec.encode_clock(stamp))
        self.paths.append(path)
        return writer

    def tap(self, episode: int, stamp: int) -> Callable[[str, Any], None] | None:
        """The tap for ``episode``, which starts at sim stamp ``stamp``."""
        if self.episodes is not None and episode not in self.episodes:
            return None
        if self._writer is None:
            self._writer = self._open(self.slug if self.episodes is None else f"{self.slug}_ep{episode}", stamp)
        return self._writer.write_message

    def episode_done(self, episode: int) -> None:
        if self._writer is None:
            return
        if self.episodes is None:
            self._writer.checkpoint()
        else:
            self._writer.close()
            self._writer = None

    def finish(self, episodes_done: int, stamp: int) -> None:
        """The suite's end, as the simulator node announces it (a per-run bag only)."""
        from arena_sim.events import suite_end_event
        if self._writer is not None and self.episodes is None:
            self._writer.write_message("/arena/events", self._codec.encode_event(suite_end_event(episodes_done, stamp)))
        self.close()

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None

