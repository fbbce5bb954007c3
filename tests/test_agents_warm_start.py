"""``python -m agents.train --init-from DIR``: a new run that starts from a trained policy
(here a residual student of ``agents.distill``) with its normalisation, frame stack and
residual, its step count from zero; and ``frame_stack`` in the hyperparameters, which the
batched env's path stacks as zoo does."""

from __future__ import annotations

import os
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
import torch
import yaml

import flexarm_env  # noqa: F401 - registers the ids
from agents.controller_config import load_controller_config
from agents.distill import distill, save_student
from agents.evaluate import (
    PolicySpec,
    ResidualAgent,
    build_policy,
    saved_frame_stack,
    saved_residual,
)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ENV_ID = "FlexArm2BT-v0"
ENV = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "PYTHONPATH": ROOT}
TINY = ["--n-envs", "2", "--seed", "3", "--eval-freq", "0", "--checkpoint-freq", "0",
        "--no-progress", "--env-kwargs", "task=reach", "max_episode_steps=40"]


def train(*args):
    return subprocess.run([sys.executable, "-m", "agents.train", *map(str, args)], cwd=ROOT,
                          env=ENV, capture_output=True, text=True, timeout=240)


@pytest.fixture(scope="module")
def student(tmp_path_factory):
    out = tmp_path_factory.mktemp("distilled")
    model, norm, record = distill("reach", ENV_ID, iterations=1, arms=2, seed=9, epochs=1,
                                  net_arch=(16,), frame_stack=2, residual="lqr",
                                  verbose=False)
    save_student(str(out), ENV_ID, model, norm, record)
    return out


def _actor(path):
    from stable_baselines3 import PPO

    policy = PPO.load(path, device="cpu").policy
    return {k: v for k, v in policy.state_dict().items() if "value" not in k
            and not k.startswith("mlp_extractor.value")}


def test_a_warm_started_run_begins_at_the_given_policy(student, tmp_path):
    """With learning rate 0 the run's actor is the student's, weight for weight; the run
    counts its own steps from 0, stacks 2 observations, keeps the student's frozen
    normalisation (norm_reward off) and is evaluated as a residual on LQR."""
    out = tmp_path / "ft"
    proc = train("--algo", "ppo", "--residual", "lqr", "--init-from", student, *TINY,
                 "--timesteps", 128, "--checkpoint-freq", 64, "--out", out,
                 "--hyperparams", "n_steps=64",
                 "batch_size=64", "n_epochs=1", "learning_rate=0.0")
    assert proc.returncode == 0, proc.stderr
    assert "trained 128 timesteps" in proc.stdout
    before, after = _actor(student / "model.zip"), _actor(out / "model.zip")
    assert before.keys() == after.keys() and len(before) >= 4
    for key in before:
        torch.testing.assert_close(after[key], before[key], rtol=0, atol=0)
    run = yaml.safe_load((out / "config.yaml").read_text())
    assert run["init_from"] == str(student) and run["residual"] == "lqr"
    zoo = yaml.safe_load((out / ENV_ID / "config.yml").read_text())
    assert zoo["frame_stack"] == 2 and "policy_kwargs" not in zoo
    assert "'norm_reward': False" in zoo["normalize"]
    # the student's statistics were frozen (agents.distill's): they stay as they were
    import pickle

    with open(student / "vecnormalize.pkl", "rb") as a, open(out / "vecnormalize.pkl", "rb") as b:
        start, end = pickle.load(a), pickle.load(b)
    assert not end.training and end.obs_rms.count == start.obs_rms.count
    np.testing.assert_array_equal(end.obs_rms.mean, start.obs_rms.mean)
    from stable_baselines3 import PPO

    assert PPO.load(out / "model.zip", device="cpu").num_timesteps == 128
    # a checkpoint belongs to the run: its frame stack and residual are the run's
    checkpoint = str(out / "checkpoints" / "rl_model_128_steps.zip")
    assert saved_frame_stack(checkpoint, ENV_ID) == 2
    assert saved_residual(checkpoint) == ("lqr", 1.0, None)
    venv = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point",
                        task="reach")
    policy = build_policy(PolicySpec("ppo", str(out), f"ppo:{out}"), venv, ENV_ID, {},
                          load_controller_config(ENV_ID))
    assert isinstance(policy, ResidualAgent) and policy.agent.frame_stack == 2
    obs, _ = venv.reset(seed=4)
    action, _ = policy.predict(obs, None, np.ones(2, dtype=bool))
    assert action.shape == (2, 2) and np.all(np.abs(action) <= 1)
    venv.close()


@pytest.mark.parametrize("extra, words", [
    ((), ["--residual lqr --residual-scale 1.0", "no residual"]),
    (("--residual", "lqr", "--residual-fade", "0.3"), ["--residual-fade 0.3"]),
    (("--residual", "lqr", "--hyperparams", "frame_stack=3"), ["2 stacked", "frame_stack=3"]),
    (("--residual", "lqr", "--resume"), ["--init-from starts a new run"]),
])
def test_a_warm_start_that_does_not_fit_the_model_is_one_line(student, tmp_path, extra, words):
    proc = train("--algo", "ppo", "--init-from", student, *extra, "--timesteps", 64,
                 "--out", tmp_path / "ft")
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and all(w in lines[0] for w in words), proc.stderr
    assert not (tmp_path / "ft" / "model.zip").exists()


def test_a_warm_start_from_another_algorithm_is_one_line(student, tmp_path):
    proc = train("--algo", "sac", "--residual", "lqr", "--init-from", student,
                 "--timesteps", 64, "--out", tmp_path / "ft")
    assert proc.returncode == 2 and "is not a SAC model" in proc.stderr, proc.stderr
