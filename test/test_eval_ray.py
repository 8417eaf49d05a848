"""The suite's Ray backend gives the local backend's files: on a local Ray instance with 2 CPUs
(in two chunks, the second with --resume), and on a cluster started with ``ray start --head``
and joined with --address, where one worker is killed and its episodes still appear once."""
from __future__ import annotations

import socket
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("ray")

from arena_eval import ray_backend, suite  # noqa: E402

SUITE = """\
suite:
  ros__parameters:
    maps: [empty]
    obstacles: [0, 2]
    speeds: [0.3]
    planners: [dwa]
    episodes: 2
    seed: 5
"""


def files(out: Path) -> dict[str, str]:
    found = {p.relative_to(out).as_posix(): p.read_text() for p in sorted(out.rglob("*")) if p.is_file()}
    assert "episodes.csv" in found and len([k for k in found if k.startswith("trajectories/")]) == 4, list(found)
    return found


@pytest.fixture(scope="module")
def local_files(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("ray_local")
    (tmp / "suite.yaml").write_text(SUITE)
    assert suite.main(["--suite", str(tmp / "suite.yaml"), "--out", str(tmp / "local")]) == 0
    return tmp / "suite.yaml", files(tmp / "local")


def test_chunks_keep_cells_apart_and_in_order():
    a, b = object(), object()
    tasks = [(a, 0), (a, 1), (a, 2), (b, 0), (b, 3)]
    assert ray_backend.chunks(tasks, 2) == [(a, [0, 1]), (a, [2]), (b, [0, 3])]


def test_a_local_ray_instance_gives_the_local_backends_files(local_files, tmp_path):
    suite_file, expected = local_files
    out = tmp_path / "ray"
    args = ["--suite", str(suite_file), "--out", str(out), "--backend", "ray", "--jobs", "2", "--chunk", "1"]
    assert suite.main(args + ["--episodes", "1"]) == 0  # the first chunk of the grid
    assert len((out / "episodes.csv").read_text().splitlines()) == 1 + 2
    assert suite.main(args + ["--resume"]) == 0
    assert files(out) == expected


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_cluster_joined_by_address_survives_a_dead_worker(local_files, tmp_path, monkeypatch):
    suite_file, expected = local_files
    ray_cli = str(Path(sys.executable).parent / "ray")
    port = _free_port()
    start = subprocess.run([ray_cli, "start", "--head", f"--port={port}", "--num-cpus=2", "--include-dashboard=false",
                            "--disable-usage-stats"], capture_output=True, text=True, timeout=120)
    assert start.returncode == 0, start.stdout[-2000:] + start.stderr[-2000:]
    marker = tmp_path / "killed_once"
    monkeypatch.setenv(ray_backend.KILL_ONCE_ENV, str(marker))
    try:
        rc = suite.main(["--suite", str(suite_file), "--out", str(tmp_path / "cluster"), "--backend", "ray",
                         "--address", f"127.0.0.1:{port}", "--chunk", "1"])
    finally:
        subprocess.run([ray_cli, "stop", "--force"], capture_output=True, timeout=120)
    assert rc == 0
    assert marker.is_file()  # a worker died, and its chunk ran again
    assert files(tmp_path / "cluster") == expected  # every episode once, same rows


def test_bad_ray_options_are_one_line_errors(tmp_path, capsys):
    (tmp_path / "suite.yaml").write_text(SUITE)
    base = ["--suite", str(tmp_path / "suite.yaml"), "--out", str(tmp_path / "out")]
    assert suite.main(base + ["--address", "127.0.0.1:1"]) == 2
    assert "--address needs --backend ray" in capsys.readouterr().err
    assert suite.main(base + ["--backend", "ray", "--chunk", "0"]) == 2
    assert "--chunk = 0 must be >= 1" in capsys.readouterr().err
    assert suite.main(base + ["--backend", "ray", "--address", f"127.0.0.1:{_free_port()}"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: --address 127.0.0.1:") and "cannot join a Ray cluster" in err and "\n" not in err
