"""The reliability drill (``python -m arena_eval.drill``): its options, its table, and one real probe."""
import pytest

from arena_eval import drill


@pytest.mark.parametrize("argv, fragment", [
    (["--probes", "kill-everything"], "unknown probe 'kill-everything'"),
    (["--probes", ","], "unknown probe"),
    (["--episodes", "1"], "--episodes = 1 must be >= 2"),
])
def test_bad_options_are_one_line_errors(capsys, argv, fragment):
    assert drill.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error:") and fragment in err and "\n" not in err


def test_the_table_names_each_probe_and_what_failed():
    ok = drill.Outcome("kill-evaluator", "1", "1", 0.4, "error: node 'evaluator' was killed by signal 9", 0,
                       True, True)
    bad = drill.Outcome("stop-local_planner", "1", "1", 61.0, "error: stalled", 0, True, False,
                        problem="--resume (exit 0) did not give the uninterrupted rows")
    lines = drill.markdown([ok, bad]).splitlines()
    assert len(lines) == 4 and lines[0].startswith("| Probe |")
    assert "| kill-evaluator | 1 (1) | 0.4 |" in lines[2] and lines[2].endswith("| yes | yes | pass |")
    assert lines[3].endswith("| yes | NO | FAIL: --resume (exit 0) did not give the uninterrupted rows |")
    assert ok.passed and not bad.passed


def test_ctrl_c_during_start_up_passes_the_drill(tmp_path, capsys):
    # The real launcher, interrupted while its nodes import: exit 130, no traceback, no node left.
    rc = drill.main(["--probes", "ctrl-c-startup", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "| ctrl-c-startup | 130 (130) |" in out and "1 of 1 probes passed" in out
