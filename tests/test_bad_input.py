"""Absurd input never ends in a traceback: every ``flexarm`` flag and every env keyword, given
huge, negative, zero, NaN or wrongly typed values, gets a one-line error naming it, or is
accepted because its documented range admits it (and then works)."""

from __future__ import annotations

import dataclasses
import math
import typing
from pathlib import Path

import numpy as np
import pytest

from flexarm_env.cli import main
from flexarm_env.config import CONFIG_DIR, read_yaml
from flexarm_env.envs.flexarm import FlexArm2BTEnv
from flexarm_env.envs.settings import EnvSettings

TABLE5 = str(CONFIG_DIR / "paper_table5.yaml")
#: Short runs, so that a value the command accepts costs little.
SIM = ["simulate", TABLE5, "--duration", "0.01", "--elements", "1", "--quiet", "--no-plots"]
ABSURD = ("1e300", "100000", "-1", "0", "nan", "inf", "abc", "")


def _run(capsys, argv):
    status = main(argv)
    return status, capsys.readouterr().err


def _one_line_error(status, err, command, names):
    assert status == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"flexarm {command}: error: "), err
    assert any(name in lines[0] for name in names), err


@pytest.fixture
def bad_files(tmp_path):
    (tmp_path / "empty.yaml").write_text("")
    (tmp_path / "broken.yaml").write_text("links: [\n")
    (tmp_path / "folder").mkdir()
    return {"missing": str(tmp_path / "missing.yaml"), "empty": str(tmp_path / "empty.yaml"),
            "broken": str(tmp_path / "broken.yaml"), "folder": str(tmp_path / "folder")}


@pytest.mark.parametrize("command", ["modes", "simulate"])
def test_bad_config_files(capsys, tmp_path, bad_files, command):
    for name, path in bad_files.items():
        extra = ["--out", str(tmp_path / f"out_{name}"), "--quiet"] if command == "simulate" \
            else []
        status, err = _run(capsys, [command, path, *extra])
        _one_line_error(status, err, command, [path])


# flag -> values that the flag's documented range admits (the rest must be refused)
MODES_FLAGS = {
    "--elements": {"100000": False},
    "--joints": {},
    "--theta2": {"1e300": True, "100000": True, "-1": True, "0": True},  # any finite angle
    "--count": {"100000": True},  # all modes when there are fewer
}


@pytest.mark.parametrize("flag", sorted(MODES_FLAGS))
def test_modes_flags(capsys, flag):
    accepted = MODES_FLAGS[flag]
    for value in ABSURD:
        status, err = _run(capsys, ["modes", TABLE5, flag, value])
        if accepted.get(value):
            assert status == 0, (value, err)
        else:
            _one_line_error(status, err, "modes", [flag])


SIMULATE_FLAGS = {
    "--duration": {},
    "--elements": {},
    "--modes": {},
    "--method": {},
    "--rtol": {},
    "--atol": {"1e300": True, "100000": True},  # >= 1e-30: no error control, but valid
    "--dt-out": {},
}


@pytest.mark.parametrize("flag", sorted(SIMULATE_FLAGS))
def test_simulate_flags(capsys, tmp_path, flag):
    accepted = SIMULATE_FLAGS[flag]
    for i, value in enumerate((*ABSURD, "1e-300")):
        argv = [*SIM, "--out", str(tmp_path / f"run{i}"), flag, value]
        status, err = _run(capsys, argv)
        if accepted.get(value):
            assert status == 0, (value, err)
        else:
            _one_line_error(status, err, "simulate", [flag.split("-", 2)[-1]])


@pytest.mark.parametrize("command", ["simulate", "reproduce"])
def test_out_flag(capsys, tmp_path, command):
    (tmp_path / "file").write_text("x")
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("x")
    head = SIM if command == "simulate" else ["reproduce", "--quick", "--quiet"]
    for out in (str(tmp_path / "file"), str(tmp_path / "full"), ""):
        status, err = _run(capsys, [*head, "--out", out])
        _one_line_error(status, err, command, ["--out"])


def test_reproduce_configs_flag(capsys, tmp_path, bad_files):
    for i, configs in enumerate((bad_files["missing"], bad_files["empty"],
                                 bad_files["folder"], "")):
        status, err = _run(capsys, ["reproduce", "--quick", "--quiet", "--out",
                                    str(tmp_path / f"r{i}"), "--configs", configs])
        _one_line_error(status, err, "reproduce", ["--configs", "paper_table2.yaml"])


# ---------------------------------------------------------------------------- env keywords
VALUES = {"huge": 1e300, "huge int": 10**30, "negative": -1, "zero": 0, "nan": math.nan,
          "string": "abc", "none": None}


def _field_cases():
    """(keyword, label, value) of every EnvSettings field: scalars directly, sequences as
    every entry, nested scales through their first field."""
    hints = typing.get_type_hints(EnvSettings)
    for f in dataclasses.fields(EnvSettings):
        default = f.default
        for label, value in VALUES.items():
            if isinstance(default, tuple):
                yield f.name, label, [value] * len(default)
            elif dataclasses.is_dataclass(default):
                first = dataclasses.fields(default)[0].name
                yield f.name, label, {first: value}
            else:
                yield f.name, label, value
        if typing.get_origin(hints[f.name]) is not None or isinstance(default, tuple):
            yield f.name, "scalar for a sequence", 1.0


def _within_documented_range(settings, key, value):
    """Whether the constructed settings hold `value` for `key` and it satisfies the field's
    documented bounds (``gt``, ``ge``, ``le`` metadata)."""
    field = {f.name: f for f in dataclasses.fields(EnvSettings)}[key]
    got = getattr(settings, key)
    meta = field.metadata
    if dataclasses.is_dataclass(got):
        first = dataclasses.fields(got)[0]
        got, meta = getattr(got, first.name), first.metadata
        value = value[first.name]
    items = got if isinstance(got, tuple) else (got,)
    if value is None:  # None: the field's automatic choice or the task's default
        return True
    expected = value if isinstance(value, list) else [value]
    assert list(items) == pytest.approx(expected), (key, got, value)
    for x in items:
        assert x > meta.get("gt", -math.inf) and x >= meta.get("ge", -math.inf), (key, x)
        assert x <= meta.get("le", math.inf), (key, x)
    return True


@pytest.mark.parametrize("key,label,value", list(_field_cases()),
                         ids=lambda v: str(v)[:20])
def test_env_keyword(key, label, value):
    kwargs = {key: value}
    if key == "deflection_amplitude":
        kwargs["task"] = "suppress"
    try:
        env = FlexArm2BTEnv(**kwargs)
    except (ValueError, TypeError) as exc:
        message = str(exc)
        assert "\n" not in message and key in message, message
        return
    assert _within_documented_range(env.settings, key, value)
    obs, _ = env.reset(seed=0)
    obs, reward, *_ = env.step(np.ones(2, dtype=np.float32))
    assert env.observation_space.contains(obs)  # clipped to its documented bounds


@pytest.mark.parametrize("value", [1e300, -1, 0, math.nan, "abc", 10**30])
def test_env_config_and_render_mode_keywords(value):
    for key in ("config", "render_mode"):
        with pytest.raises((ValueError, TypeError, FileNotFoundError)) as info:
            FlexArm2BTEnv(**{key: value})
        assert "\n" not in str(info.value) and key.split("_")[0] in str(info.value)


def test_env_config_too_fine_a_mesh_names_the_limit():
    data = read_yaml(Path(CONFIG_DIR) / "flexarm2bt_v0.yaml")
    data["discretization"]["elements_per_link"] = 100000
    with pytest.raises(ValueError, match=r"elements_per_link is too large: .* above the "
                                         r"limit of 4 GiB"):
        FlexArm2BTEnv(config=data)


def test_batched_env_with_absurdly_many_arms_names_the_limit():
    """A billion arms once died in numpy's MemoryError (101 GiB asked); the batch is sized
    before anything is allocated."""
    import gymnasium as gym

    import flexarm_env  # noqa: F401 - registers the ids

    with pytest.raises(ValueError, match=r"num_envs is too large: 1000000000 arms would need"):
        gym.make_vec("FlexArm2BT-v0", num_envs=10**9, vectorization_mode="vector_entry_point")
    venv = gym.make_vec("FlexArm2BT-v0", num_envs=1000, vectorization_mode="vector_entry_point")
    assert venv.num_envs == 1000
    venv.close()
