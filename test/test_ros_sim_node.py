"""The simulator node over DDS, in-process: topics, lockstep protocol, real time, bad parameters."""
import math

import numpy as np
import pytest

from arena_sim import codec
from arena_sim.errors import ConfigError
from ros_sim_harness import Harness, Peer, short_scenario, sim_node, wait_for


@pytest.fixture
def harness(tmp_path, monkeypatch):
    monkeypatch.setenv("ROS_LOG_DIR", str(tmp_path / "ros_log"))
    h = Harness()
    yield h
    h.close()


def base_params(tmp_path, **kw):
    p = dict(map="empty", scenario=str(short_scenario(tmp_path)), episodes=1, lockstep_stall_s=60.0)
    p.update(kw)
    return p


def test_scan_and_odom_over_dds_and_odom_moves_after_cmd_vel(harness, tmp_path):
    peer = harness.add(Peer(harness.context, listen=("/odom", "/scan", "/clock", "/goal_pose", "/obstacles")))
    sim = sim_node(harness, **base_params(tmp_path))
    wait_for(lambda: peer.got("/odom") and peer.got("/scan"), 60, "the first observation")
    scan = codec.decode_scan(peer.got("/scan")[0])
    assert scan.ranges.shape == (360,) and scan.ranges.dtype == np.float32
    assert scan.range_max == 3.5 and scan.angle_increment == pytest.approx(2 * math.pi / 360, rel=1e-6)
    assert peer.got("/scan")[0].header.frame_id == "base_scan"
    pose0, vel0, t0 = codec.decode_odom(peer.got("/odom")[0])
    np.testing.assert_allclose(pose0, [5.0, 5.0, 0.0], atol=1e-9)
    assert codec.time_to_stamp(peer.got("/scan")[0].header.stamp) == t0
    wait_for(lambda: peer.got("/goal_pose"), 10, "/goal_pose")
    np.testing.assert_allclose(codec.decode_goal(peer.got("/goal_pose")[-1]), [6.5, 5.0])
    for _ in range(5):  # five lockstep steps driving straight ahead
        n = len(peer.got("/odom"))
        stamp = codec.time_to_stamp(peer.got("/odom")[-1].header.stamp)
        peer.cmd_pub.publish(codec.encode_command(0.3, 0.0, stamp))
        wait_for(lambda: len(peer.got("/odom")) > n, 10, "the next /odom")
    pose5, vel5, t5 = codec.decode_odom(peer.got("/odom")[-1])
    assert t5 == t0 + 5 * 100_000_000
    assert pose5[0] > pose0[0] + 0.05 and abs(pose5[1] - 5.0) < 1e-9
    assert vel5[0] == pytest.approx(0.3)
    assert sim.steps == 5
    # /clock follows the observations (the peer subscribes, so it is published).
    assert codec.decode_clock(peer.got("/clock")[-1]) == t5
    # /obstacles: an empty (0, 5) cloud for a scenario without obstacles.
    assert codec.decode_obstacles(peer.got("/obstacles")[-1])[0].shape == (0, 5)


def test_map_is_latched_for_a_late_subscriber(harness, tmp_path):
    sim_node(harness, **base_params(tmp_path, expect_cmd_publisher=False))
    late = harness.add(Peer(harness.context, name="late", listen=("/map", "/goal_pose")))
    wait_for(lambda: late.got("/map") and late.got("/goal_pose"), 30, "latched /map and /goal_pose")
    world = codec.decode_map(late.got("/map")[0])
    assert world.occupied.shape == (500, 500) and world.resolution == 0.05


def test_lockstep_drops_other_stamps_and_duplicates(harness, tmp_path):
    peer = harness.add(Peer(harness.context))
    sim = sim_node(harness, **base_params(tmp_path))
    wait_for(lambda: peer.got("/odom"), 60, "the first observation")
    t0 = codec.time_to_stamp(peer.got("/odom")[0].header.stamp)
    for wrong in (t0 + 1, t0 + 200_000_000, t0 + 100_000_000):
        peer.cmd_pub.publish(codec.encode_command(0.3, 0.0, wrong))
    wait_for(lambda: sim.dropped == 3, 10, "three dropped commands")
    assert sim.steps == 0
    peer.cmd_pub.publish(codec.encode_command(0.3, 0.0, t0))
    peer.cmd_pub.publish(codec.encode_command(0.3, 0.0, t0))  # a duplicate answer
    wait_for(lambda: sim.steps == 1 and sim.dropped == 4, 10, "one step and the duplicate dropped")
    wait_for(lambda: len(peer.got("/odom")) >= 2, 10, "the second observation")
    stamps = [codec.time_to_stamp(m.header.stamp) for m in peer.got("/odom")]
    assert stamps == [t0, t0 + 100_000_000]
    bad = codec.encode_command(0.3, 0.0, t0 + 100_000_000)
    bad.twist.linear.x = math.nan
    peer.cmd_pub.publish(bad)  # malformed: dropped and logged, the node keeps running
    wait_for(lambda: sim.dropped == 5, 10, "the malformed command dropped")
    assert sim.steps == 1 and not sim.finished


def test_silence_resends_the_same_step_then_stalls(harness, tmp_path):
    peer = harness.add(Peer(harness.context))
    sim = sim_node(harness, **base_params(tmp_path, resend_s=0.2, lockstep_stall_s=1.5))
    wait_for(lambda: sim.finished, 60, "the stall")
    stamps = [codec.time_to_stamp(m.header.stamp) for m in peer.got("/odom")]
    assert len(stamps) >= 3 and len(set(stamps)) == 1  # the same step, re-sent
    assert sim.resends >= 2
    assert "stalled" in sim.error and "/cmd_vel" in sim.error and str(stamps[0]) in sim.error
    wait_for(lambda: any(e["type"] == "episode_end" for e in peer.events()), 10, "the stalled episode_end")
    end = [e for e in peer.events() if e["type"] == "episode_end"][0]
    assert end["reason"] == "stalled" and end["stamp"] == stamps[0]
    assert not any(e["type"] == "suite_end" for e in peer.events())


def test_graph_wait_names_what_is_missing(harness, tmp_path):
    sim = sim_node(harness, **base_params(tmp_path, lockstep_stall_s=1.0, expect_nodes=["local_planner"],
                                          reset_services=["/local_planner/reset"]))
    wait_for(lambda: sim.finished, 60, "the start-up stall")
    assert "node 'local_planner' is not in the graph" in sim.error
    assert "service /local_planner/reset is not available" in sim.error
    assert "no publisher on /cmd_vel" in sim.error


def test_suite_with_resets_goal_before_observation_and_terminal_step_unanswered(harness, tmp_path):
    def not_at_goal(odom):  # a terminal observation must not need an answer: never answer it
        pose, _, _ = codec.decode_odom(odom)
        return math.hypot(pose[0] - 6.5, pose[1] - 5.0) > 0.3

    peer = harness.add(Peer(harness.context, listen=("/odom", "/goal_pose", "/arena/events"), command=(0.3, 0.0),
                            answer=not_at_goal, reset_service=True))
    sim = sim_node(harness, **base_params(tmp_path, episodes=2, expect_nodes=["peer"],
                                          reset_services=["/peer/reset"]))
    wait_for(lambda: sim.finished, 90, "the suite")
    assert sim.error is None
    wait_for(lambda: any(e["type"] == "suite_end" for e in peer.events()), 10, "suite_end")
    types = [(e["type"], e.get("episode")) for e in peer.events()]
    assert types == [("episode_start", 0), ("episode_end", 0), ("episode_start", 1), ("episode_end", 1),
                     ("suite_end", None)]
    ends = [e for e in peer.events() if e["type"] == "episode_end"]
    assert [e["reason"] for e in ends] == ["goal", "goal"]
    assert ends[0]["path_m"] == pytest.approx(ends[1]["path_m"]) and ends[0]["time_s"] == ends[1]["time_s"]
    assert len(peer.reset_calls) == 2
    # Per episode the reset is called before the first observation (topics are not ordered
    # against each other, so /goal_pose is checked by its stamp: the episode's first one).
    kinds = [k for k, _ in peer.timeline if k != "goal"]
    first = kinds.index("odom")
    assert kinds[:first] == ["reset"]
    second_reset = kinds.index("reset", first)
    assert "reset" not in kinds[first:second_reset] and kinds[second_reset + 1] == "odom"
    starts = [e for e in peer.events() if e["type"] == "episode_start"]
    goals = peer.got("/goal_pose")
    assert sorted(codec.time_to_stamp(g.header.stamp) for g in goals) == [e["stamp"] for e in starts]
    # Sim time never goes back, across episodes too.
    stamps = [v for k, v in peer.timeline if k == "odom"]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    start1 = [e for e in peer.events() if e["type"] == "episode_start"][1]
    assert start1["stamp"] == ends[0]["stamp"] + 100_000_000


def test_a_not_ready_reset_answer_is_asked_again_and_the_suite_runs(harness, tmp_path):
    peer = harness.add(Peer(harness.context, listen=("/odom", "/arena/events"), command=(0.3, 0.0),
                            reset_service=True, not_ready=2))
    sim = sim_node(harness, **base_params(tmp_path, resend_s=0.1, expect_nodes=["peer"],
                                          reset_services=["/peer/reset"]))
    wait_for(lambda: sim.finished, 90, "the suite")
    assert sim.error is None and sim.episodes_done == 1
    assert len(peer.reset_calls) == 3
    kinds = [k for k, _ in peer.timeline]
    assert kinds.index("odom") > 2  # no observation before the ready answer


def test_a_reset_never_ready_fails_at_the_stall_limit_naming_why(harness, tmp_path):
    peer = harness.add(Peer(harness.context, listen=("/odom",), command=(0.3, 0.0), reset_service=True,
                            not_ready=10**6))
    sim = sim_node(harness, **base_params(tmp_path, resend_s=0.1, lockstep_stall_s=1.5, expect_nodes=["peer"],
                                          reset_services=["/peer/reset"]))
    wait_for(lambda: sim.finished, 60, "the stall")
    assert "no answer from reset service(s) /peer/reset" in sim.error
    assert "not ready: /arena/events: 0 of 1 subscriptions matched" in sim.error
    assert len(peer.reset_calls) >= 2 and not peer.got("/odom")


def test_skipped_episodes_are_not_simulated_and_keep_the_seeds_of_their_indices(harness, tmp_path):
    """Resume: ``skip_episodes`` leaves those episodes out; the others keep the seed
    SeedSequence([seed, cell_index, k]) of their index k."""
    from arena_sim.seeds import episode_seed, seed_json

    peer = harness.add(Peer(harness.context, listen=("/odom", "/arena/events"), command=(0.3, 0.0)))
    sim = sim_node(harness, **base_params(tmp_path, episodes=3, seed=7, cell_index=2, skip_episodes=[0, 2]))
    wait_for(lambda: sim.finished, 90, "the suite")
    assert sim.error is None and sim.episodes_done == 1
    wait_for(lambda: any(e["type"] == "suite_end" for e in peer.events()), 10, "suite_end")
    events = peer.events()
    assert [(e["type"], e.get("episode")) for e in events] == [("episode_start", 1), ("episode_end", 1),
                                                                ("suite_end", None)]
    assert events[0]["seed"] == seed_json(episode_seed(7, 2, 1))
    assert events[1]["reason"] == "goal"


def test_every_episode_skipped_ends_the_suite_at_once(harness, tmp_path):
    peer = harness.add(Peer(harness.context, listen=("/odom", "/arena/events"), command=(0.3, 0.0)))
    sim = sim_node(harness, **base_params(tmp_path, episodes=2, skip_episodes=[1, 0]))
    wait_for(lambda: sim.finished, 60, "the suite")
    assert sim.error is None and sim.steps == 0 and sim.episodes_done == 0
    wait_for(lambda: peer.events(), 10, "suite_end")
    assert [e["type"] for e in peer.events()] == ["suite_end"] and peer.events()[0]["episodes"] == 0
    assert not peer.got("/odom")


def test_real_time_mode_steps_on_its_own_and_stops_without_commands(harness, tmp_path):
    peer = harness.add(Peer(harness.context, listen=("/odom",)))
    sim = sim_node(harness, **base_params(tmp_path, mode="real_time", real_time_factor=10.0, cmd_timeout=0.3))
    wait_for(lambda: len(peer.got("/odom")) >= 5, 60, "five real-time steps without any command")
    pose, vel, _ = codec.decode_odom(peer.got("/odom")[-1])
    assert pose[0] == pytest.approx(5.0) and vel[0] == 0.0
    n = len(peer.got("/odom"))
    for _ in range(6):  # any stamp is fine in real time: the latest command applies
        peer.cmd_pub.publish(codec.encode_command(0.3, 0.0, 0))
        wait_for(lambda: len(peer.got("/odom")) > n, 10, "a real-time step")
        n = len(peer.got("/odom"))
    assert codec.decode_odom(peer.got("/odom")[-1])[1][0] > 0.0
    # No command for longer than cmd_timeout (0.3 sim s = 30 ms wall at 10x): the robot stops.
    wait_for(lambda: codec.decode_odom(peer.got("/odom")[-1])[1][0] == 0.0, 10, "the stop after cmd_timeout")
    assert sim.steps >= 8


@pytest.mark.parametrize("params, match", [
    ({"bogus": 1}, "unknown key 'bogus'"),
    ({"mode": "fast"}, "key 'mode' = 'fast' must be one of lockstep, real_time"),
    ({"real_time_factor": 0.0}, r"key 'real_time_factor' = 0.0 out of range"),
    ({"episodes": "many"}, "key 'episodes' = 'many' must be of type int"),
    ({"reset_services": ["local_planner/reset"]}, "absolute service name"),
    ({"timeout_s": -1.0}, "key 'timeout_s' = -1.0 out of range"),  # a core (SimParams) key
    ({"use_sim_time": True}, "use_sim_time' must be false"),
    ({"skip_episodes": [0, 1]}, r"key 'skip_episodes' entry 1 must be an episode index in \[0, 1\)"),
    ({"skip_episodes": ["0"]}, "skip_episodes"),
])
def test_bad_parameters_fail_with_one_line(harness, tmp_path, params, match):
    with pytest.raises(ConfigError, match=match):
        sim_node(harness, **base_params(tmp_path, **params))


def test_bad_map_and_scenario(harness, tmp_path):
    from arena_sim.errors import ArenaError
    with pytest.raises(ArenaError, match="nosuchmap"):
        sim_node(harness, map="nosuchmap")
    with pytest.raises(ArenaError, match="missing.yaml"):
        sim_node(harness, map="empty", scenario=str(tmp_path / "missing.yaml"))


def test_obstacles_cloud_and_markers_only_while_subscribed(harness, tmp_path):
    peer = harness.add(Peer(harness.context, listen=("/odom", "/obstacles")))
    sim = sim_node(harness, map="empty", obstacles=3, speed=0.2, episodes=1)
    wait_for(lambda: peer.got("/odom") and peer.got("/obstacles"), 60, "the first observation")
    assert sim._pubs["/obstacles/markers"].get_subscription_count() == 0
    cloud, stamp = codec.decode_obstacles(peer.got("/obstacles")[0])
    assert cloud.shape == (3, 5) and np.all((cloud[:, 4] >= 0.2 - 1e-6) & (cloud[:, 4] <= 0.3 + 1e-6))
    assert stamp == codec.time_to_stamp(peer.got("/odom")[0].header.stamp)
    viewer = harness.add(Peer(harness.context, name="viewer", listen=("/obstacles/markers",)))
    wait_for(lambda: sim._pubs["/obstacles/markers"].get_subscription_count() == 1, 30, "the viewer to match")
    peer.cmd_pub.publish(codec.encode_command(0.0, 0.0, stamp))  # one step: markers go out now
    wait_for(lambda: viewer.got("/obstacles/markers"), 30, "markers")
    markers = viewer.got("/obstacles/markers")[-1].markers
    assert len(markers) == 4 and markers[0].action == markers[0].DELETEALL
    assert [m.scale.x for m in markers[1:]] == pytest.approx([2 * r for r in cloud[:, 4]], abs=1e-6)
