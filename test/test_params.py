"""Parameter files: ROS 2 layout, validation errors that name file, key and range."""
from dataclasses import dataclass

import pytest
import yaml

from arena_sim.errors import ConfigError
from arena_sim.params import from_mapping, load_params, param
from arena_sim.types import RobotParams


@dataclass(frozen=True)
class Demo:
    gain: float = param(1.0, 0.0, 10.0)
    count: int = param(3, 1, 5)
    mode: str = param("a", choices=("a", "b"))
    flag: bool = param(False)
    pair: tuple[float, float] = param((0.2, 0.3), 0.0, 1.0)


def write(tmp_path, text):
    p = tmp_path / "p.yaml"
    p.write_text(text)
    return p


def test_robot_defaults_match_the_issue():
    r = RobotParams.load()
    assert (r.radius, r.v_min, r.v_max, r.w_max) == (0.113, 0.0, 0.3, 2.7)  # TurtleBot3 Burger; the paper's actions
    assert (r.acc_v, r.acc_w, r.control_dt, r.lidar_beams, r.lidar_range_max) == (2.5, 3.2, 0.1, 360, 3.5)
    assert r.dt_ns == 100_000_000


def test_load_and_convert(tmp_path):
    p = write(tmp_path, "demo:\n  ros__parameters:\n    gain: 2\n    pair: [0.1, 0.5]\n")
    d = load_params(Demo, p, "demo")
    assert d.gain == 2.0 and isinstance(d.gain, float) and d.pair == (0.1, 0.5) and d.count == 3


def test_overrides_are_validated(tmp_path):
    p = write(tmp_path, "demo:\n  ros__parameters: {}\n")
    assert load_params(Demo, p, "demo", {"mode": "b"}).mode == "b"
    with pytest.raises(ConfigError, match="mode"):
        load_params(Demo, p, "demo", {"mode": "c"})


@pytest.mark.parametrize("mapping, words", [
    ({"gian": 1.0}, ["unknown key 'gian'", "gain"]),
    ({"gain": 11.0}, ["'gain'", "out of range [0.0, 10.0]"]),
    ({"gain": "x"}, ["'gain'", "float"]),
    ({"count": 2.5}, ["'count'", "int"]),
    ({"count": True}, ["'count'", "int"]),
    ({"flag": 1}, ["'flag'", "bool"]),
    ({"pair": [0.1]}, ["'pair'"]),
    ({"pair": [0.1, 2.0]}, ["'pair'", "out of range"]),
])
def test_bad_values_name_the_key(mapping, words):
    with pytest.raises(ConfigError) as e:
        from_mapping(Demo, mapping, "file.yaml")
    msg = str(e.value)
    assert msg.startswith("file.yaml:")
    for w in words:
        assert w in msg


@pytest.mark.parametrize("text, words", [
    ("demo: [1, 2\n", ["not valid YAML"]),
    ("other:\n  ros__parameters: {}\n", ["'demo'"]),
    ("demo:\n  gain: 1\n", ["ros__parameters"]),
    ("- 1\n- 2\n", ["'demo'"]),
])
def test_bad_files(tmp_path, text, words):
    p = write(tmp_path, text)
    with pytest.raises(ConfigError) as e:
        load_params(Demo, p, "demo")
    assert str(p) in str(e.value)
    for w in words:
        assert w in str(e.value)


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_params(Demo, tmp_path / "nope.yaml", "demo")


def test_command_line_values_read_as_yaml_with_numbers_as_numbers():
    from arena_sim.params import parse_scalar

    assert parse_scalar("1e-4") == 1e-4 and isinstance(parse_scalar("1e-4"), float)  # YAML 1.1 says str
    assert parse_scalar("'1e-4'") == "1e-4"  # quoted: a string
    assert parse_scalar("2") == 2 and isinstance(parse_scalar("2"), int)
    assert parse_scalar("runs/x/model.pt") == "runs/x/model.pt"
    assert parse_scalar("true") is True and parse_scalar("[1, 2]") == [1, 2] and parse_scalar("") == ""
    with pytest.raises(yaml.YAMLError):
        parse_scalar("[1")


def test_parameter_files_read_exponent_floats_as_numbers(tmp_path):
    # YAML 1.1 (PyYAML) reads 1e-4 as a string; rcl reads it as a double, and so do we.
    p = write(tmp_path, "demo:\n  ros__parameters:\n    gain: 5e-1\n    pair: [1E-1, 2.5e-1]\n    mode: b\n")
    d = load_params(Demo, p, "demo")
    assert d.gain == 0.5 and d.pair == (0.1, 0.25)
    with pytest.raises(ConfigError, match="out of range"):
        load_params(Demo, write(tmp_path, "demo:\n  ros__parameters:\n    gain: 1e3\n"), "demo")
    with pytest.raises(ConfigError, match="must be one of"):  # a quoted exponent stays a string
        load_params(Demo, write(tmp_path, "demo:\n  ros__parameters:\n    mode: '1e3'\n"), "demo")


def test_one_line_shows_control_characters_and_joins_lines():
    from arena_sim.errors import one_line
    assert one_line("map '\x1b[31mred'") == "map '\\x1b[31mred'"
    assert one_line("bad YAML: character\n  in \"f.yaml\", line 3\n") == 'bad YAML: character in "f.yaml", line 3'
    assert one_line("tab\there\x07") == "tab\\there\\x07"
    assert one_line(ValueError("plain")) == "plain"
