"""Watch an episode again: ``python -m arena_eval.replay SOURCE --episode K --out ep7.gif``.

SOURCE is a rosbag2 recording (``--record``: a bag directory under OUT/bags/, or its .mcap
file) or a results directory. From a bag each frame draws the map, the robot's footprint and
heading, the scan points, the obstacles with their velocities, the global plan, the local
plan, the subgoal, the trail so far and the collisions so far, with the sim time in a corner.
A results directory holds only the trajectory files, so its frames have the map, the trail,
start, goal and collisions (no scan, no obstacles).

``--out`` ending in .gif is written with Pillow; .mp4 needs ffmpeg. ``--frame T`` writes the one
frame T seconds after the episode's start as a PNG instead. ``--every S``: sim seconds between
frames (default 0.5); ``--fps``: frames per second of the file (default 10).
Exit codes: 0 written, 2 bad input (one line: no bag, no /odom, an episode not there).
"""
from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from arena_eval import cli
from arena_sim.errors import ArenaError, ConfigError

NS = 1_000_000_000


@dataclass
class Track:
    """One episode as the replay draws it; per-stamp dicts are keyed by sim stamp [ns]."""
    label: str
    world: object | None
    start_stamp: int
    stamps: np.ndarray  # (N,) observation stamps, ascending
    poses: np.ndarray  # (N, 3)
    goal: np.ndarray | None = None
    start: np.ndarray | None = None
    scans: dict = field(default_factory=dict)  # stamp -> (M, 2) hit points in the map frame
    obstacles: dict = field(default_factory=dict)  # stamp -> (k, 5) x, y, vx, vy, radius
    subgoals: dict = field(default_factory=dict)  # stamp -> (2,)
    local_plans: dict = field(default_factory=dict)  # stamp -> (n, 2)
    plans: list = field(default_factory=list)  # [(stamp, (n, 2))], ascending
    collisions: list = field(default_factory=list)  # [(stamp, (x, y))]
    reason: str = ""


def _scan_points(scan, pose: np.ndarray) -> np.ndarray:
    r = np.asarray(scan.ranges, dtype=float)
    a = pose[2] + scan.angle_min + scan.angle_increment * np.arange(r.size)
    ok = np.isfinite(r)
    return np.column_stack([pose[0] + r[ok] * np.cos(a[ok]), pose[1] + r[ok] * np.sin(a[ok])])


def track_from_bag(path: Path, episode: int) -> Track:
    """The episode ``episode`` of a recording; BagError / ConfigError (one line) when it is not there."""
    from arena_sim import codec
    from arena_sim.bag import bag_file, decode, read_messages

    f = bag_file(path)
    events, world = [], None
    topics_seen = set()
    for topic, _stamp, raw in read_messages(f, ("/arena/events", "/map", "/odom")):
        topics_seen.add(topic)
        if topic == "/arena/events":
            events.append(json.loads(decode(topic, raw).data))
        elif topic == "/map" and world is None:
            world = codec.decode_map(decode(topic, raw))
    if "/odom" not in topics_seen:
        raise ConfigError(f"{f}: no /odom in this bag (recorded with --record-topics without /odom?): nothing to replay")
    starts = {e["episode"]: e for e in events if e.get("type") == "episode_start"}
    if episode not in starts:
        have = ", ".join(map(str, sorted(starts))) or "none (no /arena/events recorded)"
        raise ConfigError(f"{f}: episode {episode} is not in this bag (episodes there: {have})")
    start_ev = starts[episode]
    s0 = int(start_ev["stamp"])
    end_ev = next((e for e in events if e.get("type") == "episode_end" and e["episode"] == episode), None)
    s1 = int(end_ev["stamp"]) if end_ev is not None else None  # a bag cut short: up to its last message
    track = Track(label=f"{f.parent.name if f.parent.name != 'bags' else f.stem}, episode {episode}", world=world,
                  start_stamp=s0, stamps=np.zeros(0, dtype=np.int64), poses=np.zeros((0, 3)),
                  goal=np.asarray(start_ev["goal"], float), start=np.asarray(start_ev["start"], float)[:2],
                  reason=end_ev["reason"] if end_ev is not None else "cut short")
    track.collisions = [(int(e["stamp"]), np.asarray(e["position"], float)) for e in events
                        if e.get("type") == "collision" and e["episode"] == episode]
    odom, scans = {}, {}
    for topic, stamp, raw in read_messages(f, ("/odom", "/scan", "/obstacles", "/subgoal", "/local_plan", "/plan")):
        if stamp < s0 or (s1 is not None and stamp > s1):
            continue
        msg = decode(topic, raw)
        if topic == "/odom":
            odom[stamp] = codec.decode_odom(msg)[0]
        elif topic == "/scan":
            scans[stamp] = codec.decode_scan(msg)
        elif topic == "/obstacles":
            track.obstacles[stamp] = codec.decode_obstacles(msg)[0]
        elif topic == "/subgoal":
            track.subgoals[stamp] = codec.decode_pose(msg)[0][:2]
        elif topic == "/local_plan":
            track.local_plans[stamp] = codec.decode_path(msg)[0]
        else:
            track.plans.append((stamp, codec.decode_path(msg)[0]))
    track.stamps = np.array(sorted(odom), dtype=np.int64)
    track.poses = np.array([odom[s] for s in track.stamps]).reshape(-1, 3)
    track.scans = {s: _scan_points(sc, odom[s]) for s, sc in scans.items() if s in odom}
    track.plans.sort(key=lambda p: p[0])
    return track


def track_from_results(results: Path, episode: int, cell: str | None = None) -> Track:
    """The episode from a results directory's trajectory files (``cell``: the slug, when there are several)."""
    from arena_sim.world import World

    files = sorted((results / "trajectories").glob(f"*_ep{episode}.json"))
    if cell is not None:
        files = [p for p in files if p.name == f"{cell}_ep{episode}.json"]
    if not files:
        raise ConfigError(f"{results}: no trajectory of episode {episode}"
                          + (f" in cell {cell}" if cell else "") + " (trajectories/*_ep<K>.json)")
    if len(files) > 1:
        cells = ", ".join(p.name[: -len(f"_ep{episode}.json")] for p in files)
        raise ConfigError(f"{results}: episode {episode} is there for several cells; pick one with --cell ({cells})")
    try:
        d = json.loads(files[0].read_text(encoding="utf-8"))
        traj = np.asarray(d["trajectory"], dtype=float).reshape(-1, 4)
    except (OSError, ValueError, KeyError) as e:
        raise ConfigError(f"{files[0]}: not a trajectory file of arena_eval ({e})") from None
    try:
        world = World.from_name_or_path(d.get("map", ""))
    except ArenaError:
        world = None  # a map that moved: the trail alone
    stamps = np.round(traj[:, 0] * NS).astype(np.int64)
    cps = np.asarray(d.get("collision_positions", []), float).reshape(-1, 2)
    return Track(label=f"{files[0].stem}", world=world, start_stamp=int(stamps[0]) if len(stamps) else 0,
                 stamps=stamps, poses=traj[:, 1:4], goal=np.asarray(d.get("goal"), float) if d.get("goal") else None,
                 start=np.asarray(d.get("start"), float)[:2] if d.get("start") else None,
                 # The file keeps where collisions happened, not when: all are drawn from the start.
                 collisions=[(int(stamps[0]) if len(stamps) else 0, p) for p in cps], reason=d.get("reason", ""))


def frame_stamps(track: Track, every_s: float) -> list[int]:
    """Observation stamps about ``every_s`` sim seconds apart, the last one always included."""
    if not len(track.stamps):
        return []
    picked, next_t = [], track.stamps[0]
    for s in track.stamps:
        if s >= next_t:
            picked.append(int(s))
            next_t = s + int(every_s * NS)
    if picked[-1] != track.stamps[-1]:
        picked.append(int(track.stamps[-1]))
    return picked


class Painter:
    """Draws frame by frame onto one matplotlib figure (artists cleared and redrawn per frame)."""

    def __init__(self, track: Track, robot_radius: float):
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        self.plt, self.track, self.radius = plt, track, robot_radius
        self.fig, self.ax = plt.subplots(figsize=(6.4, 6.4), dpi=80)
        ax, w = self.ax, track.world
        if w is not None:
            x0, y0 = w.origin
            ax.imshow(w.occupied, origin="lower", cmap="Greys", vmin=0, vmax=1.6, interpolation="nearest",
                      extent=(x0, x0 + w.width_m, y0, y0 + w.height_m))
        pts = [track.poses[:, :2]] + [p[None] for p in (track.start, track.goal) if p is not None]
        lo, hi = np.min(np.vstack(pts), axis=0) - 3.0, np.max(np.vstack(pts), axis=0) + 3.0
        span = max(hi - lo)
        mid = (lo + hi) / 2
        ax.set_xlim(mid[0] - span / 2, mid[0] + span / 2)
        ax.set_ylim(mid[1] - span / 2, mid[1] + span / 2)
        ax.set_aspect("equal")
        ax.set_title(track.label, fontsize=9)
        if track.start is not None:
            ax.plot(*track.start, marker="s", color="tab:green", ms=7, zorder=3)
        if track.goal is not None:
            ax.plot(*track.goal, marker="*", color="tab:green", ms=12, zorder=3)
        self._dynamic: list = []

    def draw(self, stamp: int) -> None:
        from matplotlib.patches import Circle
        for a in self._dynamic:
            a.remove()
        self._dynamic = []
        t, ax, add = self.track, self.ax, self._dynamic.append
        k = int(np.searchsorted(t.stamps, stamp, side="right"))
        trail = t.poses[:k]
        if len(trail):
            add(ax.plot(trail[:, 0], trail[:, 1], color="tab:blue", lw=1.2, zorder=4)[0])
        plans = [p for s, p in t.plans if s <= stamp]
        if plans and len(plans[-1]):
            add(ax.plot(plans[-1][:, 0], plans[-1][:, 1], color="tab:orange", lw=1.0, ls="--", zorder=3,
                        label="global plan")[0])
        if stamp in t.local_plans and len(t.local_plans[stamp]):
            lp = t.local_plans[stamp]
            add(ax.plot(lp[:, 0], lp[:, 1], color="tab:purple", lw=2.0, alpha=0.6, zorder=4)[0])
        if stamp in t.scans and len(t.scans[stamp]):
            sp = t.scans[stamp]
            add(ax.scatter(sp[:, 0], sp[:, 1], s=2, color="tab:red", zorder=5))
        for x, y, vx, vy, r in t.obstacles.get(stamp, np.zeros((0, 5))):
            add(ax.add_patch(Circle((x, y), r, color="tab:gray", alpha=0.7, zorder=5)))
            if abs(vx) + abs(vy) > 1e-9:
                add(ax.arrow(x, y, 2 * vx, 2 * vy, width=0.03, color="black", zorder=6))
        if stamp in t.subgoals:
            add(ax.plot(*t.subgoals[stamp], marker="x", color="tab:purple", ms=9, mew=2, zorder=7)[0])
        if len(trail):
            x, y, th = trail[-1]
            add(ax.add_patch(Circle((x, y), self.radius, fill=False, color="tab:blue", lw=1.5, zorder=7)))
            add(ax.plot([x, x + 1.6 * self.radius * np.cos(th)], [y, y + 1.6 * self.radius * np.sin(th)],
                        color="tab:blue", lw=1.5, zorder=7)[0])
        hits = np.array([p for s, p in t.collisions if s <= stamp]).reshape(-1, 2)
        if len(hits):
            add(ax.scatter(hits[:, 0], hits[:, 1], s=60, facecolors="none", edgecolors="red", lw=1.5, zorder=8))
        add(ax.text(0.02, 0.97, f"t = {(stamp - t.start_stamp) / NS:6.1f} s   collisions {len(hits)}",
                    transform=ax.transAxes, va="top", fontsize=9, family="monospace",
                    bbox=dict(facecolor="white", alpha=0.8, lw=0)))

    def close(self) -> None:
        self.plt.close(self.fig)


def write_animation(track: Track, out: Path, robot_radius: float, every_s: float = 0.5, fps: int = 10) -> int:
    """Write the episode as a GIF (Pillow) or MP4 (ffmpeg); returns the number of frames."""
    from matplotlib import animation

    stamps = frame_stamps(track, every_s)
    if not stamps:
        raise ConfigError(f"{track.label}: the episode has no observation to draw")
    suffix = out.suffix.lower()
    if suffix == ".mp4":
        if not animation.writers.is_available("ffmpeg"):
            raise ConfigError(f"--out {out}: an .mp4 needs ffmpeg, which is not installed here; write a .gif")
        writer = animation.FFMpegWriter(fps=fps)
    elif suffix == ".gif":
        writer = animation.PillowWriter(fps=fps)
    else:
        raise ConfigError(f"--out {out}: write a .gif or an .mp4 (or use --frame T for one .png)")
    painter = Painter(track, robot_radius)
    out.parent.mkdir(parents=True, exist_ok=True)
    with cli.progress(len(stamps), 0, out.name, unit="frame") as bar:
        with writer.saving(painter.fig, str(out), dpi=painter.fig.dpi):
            for s in stamps:
                painter.draw(s)
                writer.grab_frame()
                bar.update(1)
    painter.close()
    return len(stamps)


def write_frame(track: Track, out: Path, robot_radius: float, t_s: float) -> int:
    """The frame ``t_s`` sim seconds after the episode's start (the nearest observation before it)."""
    if not len(track.stamps):
        raise ConfigError(f"{track.label}: the episode has no observation to draw")
    want = track.start_stamp + int(round(t_s * NS))
    k = max(0, int(np.searchsorted(track.stamps, want, side="right")) - 1)
    painter = Painter(track, robot_radius)
    painter.draw(int(track.stamps[k]))
    out.parent.mkdir(parents=True, exist_ok=True)
    painter.fig.savefig(out)
    painter.close()
    return int(track.stamps[k])


def main(argv: list[str] | None = None) -> int:
    p = cli.Parser(prog="python -m arena_eval.replay", description=__doc__.split("\n")[0])
    p.add_argument("source", type=Path, help="a bag (directory or .mcap) or a results directory")
    p.add_argument("--episode", type=int, required=True, help="episode index")
    p.add_argument("--out", type=Path, help="output .gif or .mp4 (or .png with --frame); default episode<K>.gif")
    p.add_argument("--frame", type=float, metavar="T", help="write one PNG: the frame T sim seconds into the episode")
    p.add_argument("--every", type=float, default=0.5, help="sim seconds between frames (default 0.5)")
    p.add_argument("--fps", type=int, default=10, help="frames per second of the animation (default 10)")
    p.add_argument("--cell", help="with a results directory holding several cells: the cell's name "
                                  "(e.g. dwa_office_o10_v0.2_s1)")
    args = p.parse_args(argv)
    try:
        if args.episode < 0:
            raise ConfigError(f"--episode {args.episode} must be >= 0")
        if not args.every > 0 or args.fps < 1:
            raise ConfigError("--every must be > 0 and --fps >= 1")
        if not args.source.exists():
            raise ConfigError(f"{args.source}: no such bag or results directory")
        from arena_sim.types import RobotParams
        radius = RobotParams.load().radius
        is_results = args.source.is_dir() and (args.source / "trajectories").is_dir()
        track = (track_from_results(args.source, args.episode, args.cell) if is_results
                 else track_from_bag(args.source, args.episode))
        if args.frame is not None:
            out = args.out or Path(f"episode{args.episode}_t{args.frame:g}.png")
            stamp = write_frame(track, out, radius, args.frame)
            print(f"frame at t = {(stamp - track.start_stamp) / NS:.1f} s written to {out}")
        else:
            out = args.out or Path(f"episode{args.episode}.gif")
            n = write_animation(track, out, radius, args.every, args.fps)
            print(f"{n} frames ({track.reason}) written to {out}")
    except ArenaError as e:
        return cli.fail(str(e))
    except KeyboardInterrupt:
        print("\ninterrupted", file=sys.stderr)
        return cli.EXIT_INTERRUPTED
    return 0


if __name__ == "__main__":
    sys.exit(main())
