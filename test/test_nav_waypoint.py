"""Intermediate planner: spatial-horizon subgoal selection on hand-made paths, replan
reasons (no_intersection, off_course, stuck), the subsample baseline, bad parameters."""
import numpy as np
import pytest

from arena_sim.errors import ConfigError, PlanningError
from arena_sim.params import from_mapping
from arena_waypoint.waypoint import WaypointGenerator, WaypointParams

S = 1_000_000_000  # ns per second


def make(path, goal=None, stamp=0, **kw):
    wg = WaypointGenerator(WaypointParams(**kw))
    path = np.asarray(path, dtype=float)
    wg.reset(path[-1] if goal is None else goal)
    assert wg.needs_plan(path[0], stamp) == "initial"
    wg.set_plan(path, stamp)
    return wg


def on_circle(p, q, r):
    return np.linalg.norm(np.asarray(p) - np.asarray(q)) == pytest.approx(r, abs=1e-9)


def test_straight_path_subgoal_is_d_ahead_along_it():
    wg = make([[0, 0], [10, 0]])
    assert wg.needs_plan((0, 0, 0), 0) is None
    sub, local = wg.update((0, 0, 0), 0)
    assert np.allclose(sub, [1.55, 0])
    assert np.allclose(local, [[0, 0], [1.55, 0]])
    # Beside the path (within the off-course distance): the forward intersection.
    sub, local = wg.update((3.0, 0.5, 1.0), S)
    assert on_circle(sub, (3.0, 0.5), 1.55) and sub[0] > 3.0 and sub[1] == 0.0
    assert np.allclose(local[0], [3.0, 0.0])  # the local plan starts at the robot's closest point


# A path from the robot that leaves the horizon (r = 1.55 around the origin), comes back into
# it and leaves it again, before heading to a far goal.
ZIGZAG = [[0, 0], [2, 0], [2, 0.5], [1.2, 0.5], [1.2, 5.0]]


def test_subgoal_is_the_intersection_nearest_the_goal_along_the_path():
    wg = make(ZIGZAG)
    sub, local = wg.update((0, 0, 0), 0)
    # Crossings at arc 1.55 ((1.55, 0)) and 3.033 ((1.467, 0.5)): the later one is chosen.
    assert np.allclose(sub, [np.sqrt(1.55 ** 2 - 0.25), 0.5])
    assert on_circle(sub, (0, 0), 1.55)
    assert np.allclose(local, [[0, 0], [2, 0], [2, 0.5], sub])
    # The third crossing ((1.2, 0.981), arc 3.78) lies beyond max_arc_ratio * d_ahead = 3.1 m;
    # the unrestricted paper rule (max_arc_ratio large) takes it.
    wg = make(ZIGZAG, max_arc_ratio=1000.0)
    sub, local = wg.update((0, 0, 0), 0)
    assert np.allclose(sub, [1.2, np.sqrt(1.55 ** 2 - 1.2 ** 2)])
    assert np.allclose(local, [[0, 0], [2, 0], [2, 0.5], [1.2, 0.5], sub])


def test_path_returning_behind_a_thin_wall_is_not_cut():
    # Up a corridor, round the end of a thin wall, back down on its other side 0.9 m away.
    path = [[0, 0], [0, 3], [0.9, 3], [0.9, -5]]
    wg = make(path)
    sub, _ = wg.update((0, 0.5, 0), 0)
    assert np.allclose(sub, [0, 2.05])  # ahead on the robot's own side of the wall
    sub_paper, _ = make(path, max_arc_ratio=1000.0).update((0, 0.5, 0), 0)
    assert sub_paper[0] == pytest.approx(0.9)  # the literal rule would jump behind the wall


def test_goal_within_d_ahead_is_the_subgoal():
    wg = make([[0, 0], [5, 0], [5, 1]])
    assert wg.needs_plan((4.5, 0.0, 0), S) is None
    sub, local = wg.update((4.5, 0.0, 0), S)
    assert np.array_equal(sub, [5, 1])
    assert np.allclose(local, [[4.5, 0], [5, 0], [5, 1]])
    # A goal off the path's end (a plan towards a snapped goal) is appended to the local plan.
    wg = make([[0, 0], [5, 0]], goal=(5.5, 0.5))
    sub, local = wg.update((4.5, 0, 0), S)
    assert np.array_equal(sub, [5.5, 0.5]) and np.allclose(local, [[4.5, 0], [5, 0], [5.5, 0.5]])


def test_no_intersection_and_off_course_replans():
    wg = make([[0, 0], [10, 0]])
    assert wg.needs_plan((5.0, 0.9, 0), S) is None
    assert wg.needs_plan((5.0, 1.2, 0), 2 * S) == "off_course"  # > 1.0 m, circle still meets the path
    assert wg.needs_plan((5.0, 2.0, 0), 3 * S) == "no_intersection"  # the horizon misses the path
    # Without a replan, update falls back to the point d_ahead along the path.
    sub, local = wg.update((5.0, 2.0, 0), 3 * S)
    assert np.allclose(sub, [6.55, 0]) and np.allclose(local, [[5, 0], [6.55, 0]])
    wg.set_plan([[5.0, 2.0], [10, 0]], 3 * S)
    assert wg.needs_plan((5.0, 2.0, 0), 3 * S) is None
    custom = make([[0, 0], [10, 0]], off_course_distance=0.5)
    assert custom.needs_plan((5.0, 0.6, 0), S) == "off_course"


def test_stuck_after_t_lim_without_moving():
    wg = make([[0, 0], [10, 0]], stamp=0)
    t_lim = int(4.0 * S)
    # Jitter below stuck_distance (0.2 m) around one spot.
    for k, x in enumerate([0.0, 0.05, 0.1, 0.05]):
        assert wg.needs_plan((x, 0, 0), k * S) is None
    assert wg.needs_plan((0.1, 0.0, 0), t_lim - 1) is None
    assert wg.needs_plan((0.1, 0.0, 0), t_lim) == "stuck"
    wg.set_plan([[0.1, 0], [10, 0]], t_lim)  # a new plan restarts the timer
    assert wg.needs_plan((0.1, 0.0, 0), t_lim) is None
    assert wg.needs_plan((0.1, 0.0, 0), 2 * t_lim - 1) is None
    assert wg.needs_plan((0.1, 0.0, 0), 2 * t_lim) == "stuck"
    # Moving on restarts it too.
    wg = make([[0, 0], [10, 0]], stamp=0)
    for k in range(20):
        assert wg.needs_plan((0.25 * k, 0, 0), k * S) is None


def test_subsample_baseline():
    wg = make([[0, 0], [3.5, 0], [3.5, 2]], mode="subsample", subsample_spacing=1.0, reach_distance=0.3)
    sub, local = wg.update((0, 0, 0), 0)
    assert np.allclose(sub, [1, 0]) and np.allclose(local, [[0, 0], [1, 0]])
    sub, _ = wg.update((0.6, 0, 0), S)  # not within reach yet
    assert np.allclose(sub, [1, 0])
    sub, _ = wg.update((0.75, 0.1, 0), 2 * S)  # reached: the next sample
    assert np.allclose(sub, [2, 0])
    sub, local = wg.update((3.1, 0, 0), 3 * S)  # passed samples are not skipped
    assert np.allclose(sub, [2, 0]) and np.allclose(local, [[3.1, 0], [2, 0]])
    for x, expect in [(2.0, [3, 0]), (3.0, [3.5, 0.5]), (3.5, [3.5, 1.5]), (3.5, [3.5, 1.5])]:
        pose = (x, 0.5 if expect[1] == 1.5 else 0.0, 0)
        sub, _ = wg.update(pose, 4 * S)
        assert np.allclose(sub, expect)
    sub, _ = wg.update((3.5, 1.5, 0), 5 * S)
    assert np.allclose(sub, [3.5, 2])  # the path's end is the last sample
    sub, _ = wg.update((3.5, 2.0, 0), 6 * S)
    assert np.allclose(sub, [3.5, 2])
    # No replanning after the first plan, however far off course or long stuck.
    assert wg.needs_plan((9.0, 9.0, 0), 7 * S) is None
    assert wg.needs_plan((9.0, 9.0, 0), 70 * S) is None


def test_without_a_plan_the_goal_is_the_subgoal():
    wg = WaypointGenerator()
    wg.reset((4.0, 1.0))
    sub, local = wg.update((1.0, 1.0, 0.3), 0)
    assert np.array_equal(sub, [4, 1]) and np.array_equal(local, [[1, 1], [4, 1]])
    assert wg.needs_plan((1.0, 1.0, 0.3), 0) == "initial"


def test_bad_plans_keep_the_old_plan_and_reset_forgets_it():
    wg = make([[0, 0], [10, 0]])
    for bad in ([], [[0, 0, 0]], [[0, 0], [np.nan, 1]]):
        with pytest.raises(PlanningError, match="plan must be"):
            wg.set_plan(bad, S)
    assert np.array_equal(wg.path, [[0, 0], [10, 0]])
    wg.reset((3, 3))
    assert wg.path is None and wg.needs_plan((0, 0, 0), 2 * S) == "initial"
    with pytest.raises(RuntimeError, match="reset"):
        WaypointGenerator().needs_plan((0, 0, 0), 0)
    with pytest.raises(PlanningError, match="goal"):
        WaypointGenerator().reset((np.inf, 0))


def test_waypoint_params_file_and_bad_values(tmp_path):
    p = WaypointParams.load()
    assert p.mode == "spatial_horizon" and p.d_ahead == 1.55 and p.t_lim == 4.0
    for bad, match in [({"mode": "carrot"}, "mode.*must be one of spatial_horizon, subsample"),
                       ({"d_ahead": -1.0}, "d_ahead.*out of range"),
                       ({"t_lim": "4 s"}, "t_lim.*must be of type float"),
                       ({"max_arc_ratio": 0.5}, "max_arc_ratio.*out of range"),
                       ({"lookahead": 2.0}, "unknown key 'lookahead'")]:
        with pytest.raises(ConfigError, match=match):
            from_mapping(WaypointParams, bad, "waypoint.yaml")
    f = tmp_path / "wp.yaml"
    f.write_text("waypoint_generator:\n  ros__parameters:\n    stuck_distance: 0.0\n")
    with pytest.raises(ConfigError, match="stuck_distance.*out of range"):
        WaypointParams.load(f)
    f.write_text("waypoint:\n  ros__parameters: {}\n")
    with pytest.raises(ConfigError, match="waypoint_generator"):
        WaypointParams.load(f)


def test_failed_plan_backs_off_for_t_lim():
    wg = WaypointGenerator(WaypointParams(t_lim=2.0))
    wg.reset((9.0, 0.0))
    assert wg.needs_plan((0, 0, 0), 0) == "initial"
    wg.plan_failed(0)  # e.g. the goal is enclosed by obstacles for now
    assert wg.needs_plan((0, 0, 0), S) is None
    assert np.array_equal(wg.update((0, 0, 0), S)[0], [9, 0])  # drive towards the goal meanwhile
    assert wg.needs_plan((0, 0, 0), 2 * S) == "initial"
    wg.set_plan([[0, 0], [9, 0]], 2 * S)
    # A failed replan keeps the old plan; a stuck robot is asked about again after t_lim.
    assert wg.needs_plan((0.05, 0, 0), 4 * S) == "stuck"
    wg.plan_failed(4 * S)
    assert wg.needs_plan((0.05, 0, 0), 5 * S) is None
    assert np.array_equal(wg.path, [[0, 0], [9, 0]])
    assert wg.needs_plan((0.05, 0, 0), 6 * S) == "stuck"


def test_a_new_plan_at_the_same_pose_gives_its_own_subgoal_and_answers_are_not_shared():
    # needs_plan and update share one computation per (plan, position); it must not outlive either.
    wg = make([[0, 0], [10, 0]])
    assert wg.needs_plan((0, 0, 0), 0) is None
    sub, _ = wg.update((0, 0, 0), 0)
    sub[:] = 99.0  # a caller's change to the answer must not reach the next one
    assert np.allclose(wg.update((0, 0, 0), S)[0], [1.55, 0])
    wg.set_plan([[0, 0], [0, 10]], S)
    assert wg.needs_plan((0, 0, 0), S) is None
    assert np.allclose(wg.update((0, 0, 0), S)[0], [0, 1.55])
    wg.reset([-10.0, 0.0])  # a new goal at the same pose: the old plan is gone
    assert wg.needs_plan((0, 0, 0), 2 * S) == "initial"


def _vectorised_closest(path, p):
    """The numpy form _Path.closest had before it was compiled: the oracle, bit for bit."""
    dd = np.einsum("ij,ij->i", path.d, path.d)
    t = np.einsum("ij,ij->i", p - path.a, path.d) / np.where(dd > 0, dd, 1.0)
    t = np.clip(np.where(dd > 0, t, 0.0), 0.0, 1.0)
    q = path.a + t[:, None] * path.d
    dist = np.linalg.norm(q - p, axis=1)
    k = int(np.argmin(dist))
    return float(dist[k]), q[k], float(path.s[k] + t[k] * path.seg_len[k])


def _vectorised_circle_hits(path, p, r):
    f = path.a - p
    a = np.einsum("ij,ij->i", path.d, path.d)
    b = 2.0 * np.einsum("ij,ij->i", f, path.d)
    c = np.einsum("ij,ij->i", f, f) - r * r
    disc = b * b - 4.0 * a * c
    ok = (a > 0) & (disc >= 0)
    root = np.sqrt(np.where(ok, disc, 0.0))
    den = np.where(ok, 2.0 * a, 1.0)
    t = np.stack([(-b - root) / den, (-b + root) / den], axis=1)
    seg, which = np.nonzero(ok[:, None] & (t >= 0.0) & (t <= 1.0))
    tt = t[seg, which]
    return path.a[seg] + tt[:, None] * path.d[seg], path.s[seg] + tt * path.seg_len[seg]


def test_compiled_path_queries_equal_the_vectorised_form_bit_for_bit():
    from arena_waypoint.waypoint import _Path
    rng = np.random.default_rng(3)
    for _ in range(200):
        pts = np.cumsum(rng.normal(0.0, 0.3, size=(rng.integers(2, 60), 2)), axis=0)
        pts[rng.integers(0, len(pts))] = pts[0]  # repeated vertices: zero-length segments
        path, p, r = _Path(pts), rng.normal(0.0, 2.0, size=2), float(rng.uniform(0.1, 3.0))
        dist, q, arc = path.closest(p)
        ref = _vectorised_closest(path, p)
        assert (dist, arc) == (ref[0], ref[2]) and np.array_equal(q, ref[1])
        got, want = path.circle_hits(p, r), _vectorised_circle_hits(path, p, r)
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])
