"""Training on rl_zoo3: the shipped zoo files train under ``python -m rl_zoo3.train`` and load
in ``rl_zoo3.enjoy``, ``agents.train`` trains TQC and residual-on-LQR agents on the batched
env and leaves run folders zoo can read, and two Optuna workers share one study."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ENV = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "PYTHONPATH": ROOT}
ZOO = ["--env", "FlexArm2BT-v0", "--gym-packages", "flexarm_env", "--seed", "0",
       "--num-threads", "1", "--device", "cpu", "--env-kwargs", "max_episode_steps:40"]


def run(module, *args, timeout=300):
    return subprocess.run([sys.executable, "-m", module, *map(str, args)], cwd=ROOT, env=ENV,
                          capture_output=True, text=True, timeout=timeout)


def check(proc):
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]


# ---------------------------------------------------------------------------- rl_zoo3
@pytest.mark.parametrize("algo, params", [
    ("ppo", ["n_envs:2", "n_steps:64", "batch_size:64", "n_epochs:2"]),
    ("tqc", ["n_envs:2", "learning_starts:64", "buffer_size:1000", "batch_size:32"]),
])
def test_rl_zoo3_trains_on_the_shipped_config_and_enjoy_replays_it(tmp_path, algo, params):
    from rl_zoo3.utils import ALGOS

    logs = tmp_path / "logs"
    check(run("rl_zoo3.train", "--algo", algo, *ZOO, "-conf", f"configs/{algo}.yaml",
              "-n", 256, "-f", logs, "--eval-freq", -1, "-params", *params))
    folder = logs / algo / "FlexArm2BT-v0_1"
    model = ALGOS[algo].load(folder / "FlexArm2BT-v0.zip", device="cpu")
    assert model.num_timesteps >= 256
    assert (folder / "FlexArm2BT-v0" / "vecnormalize.pkl").is_file()
    if algo == "ppo":
        import torch.nn as nn

        assert model.n_steps == 64 and model.policy_kwargs["log_std_init"] == -0.5
        assert model.policy_kwargs["activation_fn"] is nn.Tanh
    else:
        assert model.top_quantiles_to_drop_per_net == 2 and model.gradient_steps == -1
    proc = run("rl_zoo3.enjoy", "--algo", algo, "--env", "FlexArm2BT-v0", "--gym-packages",
               "flexarm_env", "-f", logs, "--exp-id", 1, "-n", 50, "--no-render",
               "--device", "cpu")
    check(proc)


# ---------------------------------------------------------------------------- agents.train
TINY = ["--n-envs", "2", "--seed", "4", "--eval-freq", "0", "--checkpoint-freq", "0",
        "--no-progress", "--env-kwargs", "max_episode_steps=40"]


def test_agents_train_tqc_with_a_lqr_residual_on_the_batched_env(tmp_path):
    import yaml
    from sb3_contrib import TQC

    out = tmp_path / "tqc" / "FlexArm2BT-v0_1"
    check(run("agents.train", "--algo", "tqc", *TINY, "--residual", "lqr",
              "--residual-scale", "0.2", "--timesteps", 200, "--out", out,
              "--hyperparams", "learning_starts=50", "buffer_size=1000", "batch_size=32"))
    model = TQC.load(out / "model.zip", device="cpu")
    assert model.num_timesteps >= 200
    config = yaml.safe_load((out / "config.yaml").read_text())
    assert config["residual"] == "lqr" and config["residual_scale"] == 0.2
    assert config["vec_env"] == "native" and config["algo"] == "tqc"
    zoo = yaml.safe_load((out / "FlexArm2BT-v0" / "config.yml").read_text())
    assert zoo["env_wrapper"] == [{"agents.residual.ResidualLQR": {"scale": 0.2}}]
    # zoo's enjoy replays the run folder (named as zoo names its own) with the residual
    proc = run("rl_zoo3.enjoy", "--algo", "tqc", "--env", "FlexArm2BT-v0", "--gym-packages",
               "flexarm_env", "-f", tmp_path, "--exp-id", 1, "-n", 45,
               "--no-render", "--device", "cpu")
    check(proc)


def test_agents_train_dummy_vec_env_with_a_residual(tmp_path):
    from stable_baselines3 import PPO

    out = tmp_path / "ppo"
    import yaml

    check(run("agents.train", "--algo", "ppo", *TINY, "--vec-env", "dummy", "--residual",
              "lqr", "--residual-fade", "0.5", "--timesteps", 128, "--out", out,
              "--hyperparams", "n_steps=64", "batch_size=64", "n_epochs=1"))
    assert PPO.load(out / "model.zip", device="cpu").num_timesteps >= 128
    assert (out / "vecnormalize.pkl").is_file()
    assert yaml.safe_load((out / "config.yaml").read_text())["residual_fade"] == 0.5
    zoo = yaml.safe_load((out / "FlexArm2BT-v0" / "config.yml").read_text())
    assert zoo["env_wrapper"] == [{"agents.residual.ResidualLQR": {"scale": 1.0, "fade": 0.5}}]


# ---------------------------------------------------------------------------- Optuna
def add_finished_trial(study, params):
    """A completed trial (value 0) of `study` with exactly `params`, each in a distribution
    of its type around its value, as if a sampler had drawn them."""
    import optuna

    def distribution(value):
        if isinstance(value, str):
            return optuna.distributions.CategoricalDistribution([value])
        if isinstance(value, int):
            return optuna.distributions.IntDistribution(value - 1, value + 1)
        return optuna.distributions.FloatDistribution(value - 1, value + 1)

    study.add_trial(optuna.trial.create_trial(
        params=params, distributions={k: distribution(v) for k, v in params.items()},
        value=0.0))


def test_two_optuna_workers_complete_distinct_trials_of_one_study(tmp_path):
    import optuna

    storage = f"sqlite:///{tmp_path / 'study.db'}"
    # As docs/training.md says: create the study once, then start the workers (two processes
    # creating a fresh database at the same instant race on its schema).
    optuna.create_study(storage=storage, study_name="s", direction="maximize")
    common = ["--algo", "sac", "--n-envs", "1", "--no-progress",
              "--env-kwargs", "max_episode_steps=20", "--hyperparams", "learning_starts=1000",
              "buffer_size=1000", "-optimize", "--storage", storage, "--study-name", "s",
              "--n-trials", "1", "--timesteps", "60", "--n-evaluations", "1",
              "--eval-episodes", "1", "--pruner", "none", "--no-optim-plots"]
    workers = [subprocess.Popen(
        [sys.executable, "-m", "agents.train", *common, "--seed", str(i),
         "--out", str(tmp_path / f"w{i}"),
         "--optimization-log-path", str(tmp_path / f"trials{i}")],
        cwd=ROOT, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        for i in range(2)]
    outputs = [worker.communicate(timeout=300)[0] for worker in workers]
    assert [w.returncode for w in workers] == [0, 0], "\n----\n".join(
        out[-2500:] for out in outputs)
    study = optuna.load_study(study_name="s", storage=storage)
    assert [t.state for t in study.trials] == [optuna.trial.TrialState.COMPLETE] * 2
    assert sorted(t.number for t in study.trials) == [0, 1]
    done = [sorted(p.name for p in (tmp_path / f"trials{i}").iterdir()) for i in range(2)]
    assert sorted(done[0] + done[1]) == ["trial_0", "trial_1"]
    assert all(np.isfinite(t.value) for t in study.trials)
    # SAC's gradient steps follow the trial's replay ratio (zoo's own: one per train_freq)
    from agents.zoo_experiment import REPLAY_RATIO_RANGE, gradient_steps_for
    for t in study.trials:
        assert REPLAY_RATIO_RANGE[0] <= t.params["replay_ratio"] <= REPLAY_RATIO_RANGE[1]
        assert t.user_attrs["gradient_steps"] == gradient_steps_for(
            t.params["replay_ratio"], t.params["train_freq"], 1)


def test_optuna_trials_are_scored_on_the_validation_episodes_whatever_the_worker_seed(
        tmp_path):
    import argparse

    import gymnasium as gym

    from agents.run_folder import VALIDATION_SEED
    from agents.zoo_experiment import FlexArmExperiment

    def first_observations(seed, optimize, n=4):
        experiment = FlexArmExperiment(
            argparse.Namespace(), out=str(tmp_path / f"{seed}{optimize}"), algo="ppo",
            env_id="FlexArm2BT-v0", seed=seed, optimize_hyperparameters=optimize,
            env_kwargs={"task": "reach"}, residual="lqr", residual_scale=0.3)
        env = experiment.create_envs(n, eval_env=True)
        first = env.reset()
        for _ in range(25):  # an evaluation, with auto-resets (episodes of 20 steps)
            env.step(np.full((n, 2), 0.5, dtype=np.float32))
        assert np.array_equal(env.reset(), first), "a second evaluation starts elsewhere"
        env.close()
        return first

    def episodes(seed, n=4):
        venv = gym.make_vec("FlexArm2BT-v0", num_envs=n, vectorization_mode="vector_entry_point",
                            task="reach")
        return venv.reset(seed=seed)[0]

    worker1, worker2 = first_observations(1, True), first_observations(2, True)
    np.testing.assert_array_equal(worker1, worker2)
    np.testing.assert_array_equal(worker1, episodes(VALIDATION_SEED))
    # a training run's own evaluation episodes follow its seed
    np.testing.assert_array_equal(first_observations(1, False), episodes(1 + 10_000))


def test_optuna_searches_the_residual_scale_and_the_initial_action_noise(tmp_path):
    import optuna

    from agents.zoo_experiment import LOG_STD_INIT_RANGE, RESIDUAL_SCALE_RANGE

    storage = f"sqlite:///{tmp_path / 'study.db'}"
    study = optuna.create_study(storage=storage, study_name="r", direction="maximize")
    # a cheap trial: zoo's own parameters fixed, the two added ones left to the sampler
    study.enqueue_trial({"n_steps_pow": 5, "batch_size_pow": 5, "n_epochs": 1,
                         "net_arch": "tiny"}, skip_if_exists=False)
    check(run("agents.train", "--algo", "ppo", "--residual", "lqr", *TINY, "-optimize",
              "--storage", storage, "--study-name", "r", "--n-trials", "1", "--timesteps",
              64, "--n-evaluations", "1", "--eval-episodes", "2", "--pruner", "none",
              "--no-optim-plots", "--out", tmp_path / "w"))
    trial, = optuna.load_study(study_name="r", storage=storage).trials
    assert trial.state == optuna.trial.TrialState.COMPLETE and np.isfinite(trial.value)
    # the value counts the evaluation's successes first, then its mean return
    assert trial.user_attrs["successes"] in (0, 1, 2)
    assert trial.value == pytest.approx(1000 * trial.user_attrs["successes"]
                                        + trial.user_attrs["mean_return"], abs=1e-9)
    assert trial.params["n_steps_pow"] == 5
    assert LOG_STD_INIT_RANGE[0] <= trial.params["log_std_init"] <= LOG_STD_INIT_RANGE[1]
    assert RESIDUAL_SCALE_RANGE[0] <= trial.params["residual_scale"] <= RESIDUAL_SCALE_RANGE[1]


def test_a_tuned_off_policy_trial_sets_gradient_steps_from_its_replay_ratio(tmp_path):
    import argparse

    import optuna

    from agents.zoo_experiment import FlexArmExperiment, gradient_steps_for

    assert gradient_steps_for(0.5, 3, 4) == 6 and gradient_steps_for(0.125, 1, 1) == 1
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    study = optuna.create_study(storage=storage, study_name="t", direction="maximize")
    params = {"one_minus_gamma": 0.01, "batch_size_pow": 7, "learning_rate": 3e-4,
              "train_freq": 3, "tau": 0.02, "net_arch": "small", "replay_ratio": 0.5}
    for _ in range(2):  # zoo skips --trial-id 0
        add_finished_trial(study, params)

    def hyperparameters(**custom):
        experiment = FlexArmExperiment(
            argparse.Namespace(), out=str(tmp_path / "run"), algo="sac",
            env_id="FlexArm2BT-v0", config=os.path.join(ROOT, "configs", "sac.yaml"),
            storage=storage, study_name="t", trial_id=1,
            hyperparams=custom or None)
        return experiment.read_hyperparameters()

    hyper, saved = hyperparameters()
    # configs/sac.yaml's 4 envs at 3 steps a rollout: 12 transitions, 6 updates at 0.5
    assert hyper["n_envs"] == 4 and hyper["train_freq"] == 3
    assert hyper["gradient_steps"] == 6 == saved["gradient_steps"]
    assert "replay_ratio" not in hyper and "replay_ratio" not in saved
    assert hyperparameters(gradient_steps=1)[0]["gradient_steps"] == 1  # --hyperparams wins


def test_an_evaluation_counts_the_first_episode_of_each_env_once():
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv

    from agents.zoo_experiment import SameEpisodesVecEnv, tuning_score

    class Episodes(gym.Env):
        """Episodes of `length` steps; the k-th succeeds when k is even."""
        observation_space = gym.spaces.Box(-1, 1, (1,))
        action_space = gym.spaces.Box(-1, 1, (1,))

        def __init__(self, length):
            self.length, self.episode = length, -1

        def reset(self, seed=None, options=None):
            super().reset(seed=seed)
            self.t, self.episode = 0, self.episode + 1
            return np.zeros(1, np.float32), {}

        def step(self, action):
            self.t += 1
            done = self.t == self.length
            return np.zeros(1, np.float32), 0.0, done, False, {
                "is_success": done and self.episode % 2 == 0}

    env = SameEpisodesVecEnv(DummyVecEnv([lambda: Episodes(1), lambda: Episodes(3),
                                          lambda: Episodes(5)]), seed=0)
    env.reset()
    for _ in range(4):  # env 0 ends 4 episodes (True, False, True, False), env 1 one (True)
        env.step(np.zeros((3, 1), np.float32))
    assert env.first_success == [True, True, None] and env.successes == 2
    env.reset()
    assert env.successes is None
    assert tuning_score(-120.5, 39) == 39 * 1000 - 120.5 and tuning_score(-3.0, None) == -3.0


def test_a_tuned_trial_sets_the_residual_scale_and_the_initial_action_noise(tmp_path):
    import argparse

    import optuna
    import torch.nn as nn

    from agents.run_folder import TrainingError
    from agents.zoo_experiment import FlexArmExperiment

    storage = f"sqlite:///{tmp_path / 'study.db'}"
    study = optuna.create_study(storage=storage, study_name="t", direction="maximize")
    params = {"batch_size_pow": 6, "n_steps_pow": 7, "one_minus_gamma": 0.01,
              "one_minus_gae_lambda": 0.05, "learning_rate": 1e-4, "ent_coef": 1e-6,
              "clip_range": 0.2, "n_epochs": 5, "max_grad_norm": 0.5, "net_arch": "tiny",
              "activation_fn": "tanh", "log_std_init": -2.25, "residual_scale": 0.4}
    add_finished_trial(study, params)

    def experiment(residual):
        return FlexArmExperiment(argparse.Namespace(), out=str(tmp_path / "run"), algo="ppo",
                                 env_id="FlexArm2BT-v0", residual=residual)

    residual = experiment("lqr")
    hyper = residual.load_trial(storage, "t", 0)
    assert residual.residual_scale == 0.4
    assert hyper["policy_kwargs"] == {"net_arch": {"pi": [64], "vf": [64]},
                                      "activation_fn": nn.Tanh, "log_std_init": -2.25}
    assert hyper["n_steps"] == 128 and hyper["gamma"] == pytest.approx(0.99)
    with pytest.raises(TrainingError, match="pass --residual"):
        experiment(None).load_trial(storage, "t", 0)
