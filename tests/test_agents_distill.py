"""DAgger distillation of MPC (agents/distill.py): expert rollouts are MPC's, the refit lowers
the imitation loss, and the saved student is an SB3 model that agents.evaluate runs."""

from __future__ import annotations

import json
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
import torch

import flexarm_env  # noqa: F401 - registers the ids
from agents.controller_config import load_controller_config
from agents.distill import _fit, _mean_action, _student, collect, distill
from agents.evaluate import PolicySpec, load_sb3_agent, run_episodes
from agents.mpc import MPCPolicy, load_mpc_config

ENV_ID = "FlexArm2BT-v0"


@pytest.fixture(scope="module")
def venv():
    venv = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point",
                        task="suppress")
    yield venv
    venv.close()


def _expert(venv):
    return MPCPolicy.from_env(venv, load_controller_config(ENV_ID), load_mpc_config(ENV_ID))


def test_expert_rollout_labels_are_the_mpc_episode(venv):
    """With beta = 1 the executed actions are the expert's, so the labels of a rollout are
    the actions of an MPC run of the same seeded episodes (the rows of both runs agree)."""
    student = _student("suppress", ENV_ID, 0, (8,))
    X, Y, stats = collect(_expert(venv), student, venv, seed=7, beta=1.0,
                          rng=np.random.default_rng(0))
    assert X.shape == (2 * 300, venv.single_observation_space.shape[0]) and Y.shape == (600, 2)
    assert np.all(np.abs(Y) <= 1.0)
    expert = _expert(venv)
    actions = []

    class Recorder:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            a, s = expert.predict(obs, state, episode_start, deterministic)
            actions.append(np.asarray(a).copy())
            return a, s

    run_episodes(Recorder(), venv, seed=7)
    np.testing.assert_array_equal(np.concatenate(actions), Y)
    assert stats["terminated_rate"] == 0.0


def test_refit_lowers_the_imitation_loss():
    rng = np.random.default_rng(0)
    student = _student("reach", ENV_ID, 0, (32, 32))
    X = rng.normal(size=(512, student.observation_space.shape[0])).astype(np.float32)
    Y = np.tanh(X[:, :2] - X[:, 2:4]).astype(np.float32)
    with torch.no_grad():
        before = float(torch.mean((_mean_action(student, torch.as_tensor(X)) -
                                   torch.as_tensor(Y)) ** 2))
    after = _fit(student, X, Y, epochs=30, batch=64, lr=3e-3, rng=rng)
    assert after < 0.2 * before


def test_distilled_student_loads_and_runs_as_an_sb3_agent(tmp_path, venv):
    student, record = distill("suppress", ENV_ID, iterations=2, arms=2, seed=123, epochs=2,
                              net_arch=(16,), verbose=False)
    assert [h["samples"] for h in record["history"]] == [600, 1200]
    assert record["history"][0]["beta"] == 1.0 and record["history"][1]["beta"] == 0.5
    path = tmp_path / "model.zip"
    student.save(path)
    agent = load_sb3_agent(PolicySpec("ppo", str(path), f"ppo:{path}"), ENV_ID, {},
                           venv.single_observation_space)
    rows, _ = run_episodes(agent, venv, seed=1)
    assert len(rows) == 2 and all(np.isfinite(r["return"]) for r in rows)


def test_cli_rejects_bad_arguments_in_one_line(tmp_path):
    out = subprocess.run([sys.executable, "-m", "agents.distill", "--iterations", "0",
                          "--out", str(tmp_path)], capture_output=True, text=True)
    assert out.returncode == 2
    assert out.stderr.strip().count("\n") == 0 and "--iterations" in out.stderr
    (tmp_path / "distill.json").write_text(json.dumps({}))
    out = subprocess.run([sys.executable, "-m", "agents.distill", "--out", str(tmp_path)],
                         capture_output=True, text=True)
    assert out.returncode == 2 and "--force" in out.stderr
