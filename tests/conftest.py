"""Shared test fixtures: the shipped config files and ready-made environments.

Fixtures that build an environment reset it with seed 0; module-scoped ones are shared by the
tests of one file, so a test that changes such an env's state must reset it itself.
"""

from __future__ import annotations

import copy
import pathlib
from collections.abc import Callable, Iterator

import gymnasium as gym
import pytest

import flexarm_env
from flexarm_env.config import CONFIG_DIR, read_yaml

#: The repository root (for subprocess runs of the CLIs).
ROOT = pathlib.Path(__file__).resolve().parents[1]


def config_path(env_id: str = "FlexArm2BT-v0") -> pathlib.Path:
    """The shipped YAML config of a registered env id."""
    return CONFIG_DIR / f"{flexarm_env.ENV_IDS[env_id]}.yaml"


_YAML: dict[str, dict] = {}


@pytest.fixture
def env_yaml() -> Callable[[str], dict]:
    """``env_yaml(env_id="FlexArm2BT-v0")``: a fresh, modifiable dict of the env id's config."""

    def load(env_id: str = "FlexArm2BT-v0") -> dict:
        if env_id not in _YAML:
            _YAML[env_id] = read_yaml(config_path(env_id))
        return copy.deepcopy(_YAML[env_id])

    return load


def _env(task: str) -> Iterator[gym.Env]:
    env = gym.make("FlexArm2BT-v0", task=task)
    env.reset(seed=0)
    yield env
    env.close()


@pytest.fixture(scope="module")
def reach_env() -> Iterator[gym.Env]:
    """``gym.make("FlexArm2BT-v0", task="reach")``, reset with seed 0."""
    yield from _env("reach")


@pytest.fixture(scope="module")
def suppress_env() -> Iterator[gym.Env]:
    """``gym.make("FlexArm2BT-v0", task="suppress")``, reset with seed 0."""
    yield from _env("suppress")


@pytest.fixture(scope="session")
def controller_config():
    """The shipped controller settings of ``FlexArm2BT-v0`` (``configs/lqr.yaml``)."""
    from agents.controller_config import load_controller_config

    return load_controller_config("FlexArm2BT-v0")
