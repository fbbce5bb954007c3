"""The run folder of :mod:`agents.train` and the settings its experiment shares with it.

Light (no torch, SB3 or rl_zoo3): both the command line (:mod:`agents.train`) and the
experiment (:mod:`agents.zoo_experiment`) import it, so that ``python -m agents.train`` and
the experiment raise and catch the same :class:`TrainingError`.
"""

from __future__ import annotations

import os

__all__ = ["DISCRETE_ONLY", "EVAL_SEED_OFFSET", "REWARD_TERMS", "VALIDATION_SEED", "ZOO_KEYS",
           "RunPaths", "TrainingError", "run_folder_of"]

#: Reward terms of the env's ``info`` logged to TensorBoard.
REWARD_TERMS = ("reward_tip", "reward_deflection", "reward_rate", "reward_control")
#: Seed offset of a training run's evaluation env (its episodes: ``seed + 10000 + i``).
EVAL_SEED_OFFSET = 10_000
#: Seed of the first validation episode (episode i uses seed + i): the episodes on which
#: ``agents.select_checkpoint`` chooses a checkpoint and every Optuna trial is scored,
#: whatever the worker's ``--seed``.
VALIDATION_SEED = 5000
#: rl_zoo3 algorithms for discrete actions only (the FlexArm action is a Box).
DISCRETE_ONLY = ("dqn", "qrdqn")
#: Keys of a zoo hyperparameter entry that are not keywords of the algorithm.
ZOO_KEYS = ("n_envs", "n_timesteps", "policy", "normalize", "env_kwargs", "env_wrapper",
            "vec_env_wrapper", "callback", "frame_stack", "monitor_kwargs", "noise_type",
            "noise_std")
_FILES = {"config": "config.yaml", "model": "model.zip", "vecnormalize": "vecnormalize.pkl",
          "best_model": "best_model.zip", "best_vecnormalize": "best_vecnormalize.pkl",
          "replay_buffer": "replay_buffer.pkl", "checkpoints": "checkpoints",
          "tensorboard": "tb", "evaluations": "evaluations.npz"}


class TrainingError(Exception):
    """A problem with the command line, the configuration or the output folder (one line)."""


class RunPaths:
    """The files of a run folder: an attribute for each of :data:`_FILES`, and zoo's
    ``zoo_params`` folder (with ``zoo_config``, the hyperparameters zoo saves for ``enjoy``)
    and ``zoo_model`` link."""

    def __init__(self, out: str, env_id: str):
        self.out = out
        for key, name in _FILES.items():
            setattr(self, key, os.path.join(out, name))
        self.zoo_params, self.zoo_model = os.path.join(out, env_id), os.path.join(
            out, f"{env_id}.zip")
        self.zoo_config = os.path.join(self.zoo_params, "config.yml")

    def owned(self) -> list[str]:
        """Every path a run writes (what ``--force`` removes)."""
        names = [*_FILES.values(), os.path.basename(self.zoo_params),
                 os.path.basename(self.zoo_model)]
        if os.path.isdir(self.out):
            names += [n for n in os.listdir(self.out) if n.endswith(".monitor.csv")]
        return [os.path.join(self.out, name) for name in names]

    def holds_run(self) -> bool:
        return any(os.path.exists(p) for p in (self.config, self.model, self.best_model))


def run_folder_of(model_path: str) -> str:
    """The run folder a model file belongs to: the folder holding it, or for a checkpoint
    (``<run>/checkpoints/rl_model_<N>_steps.zip``) the run above (its saved settings)."""
    folder = os.path.dirname(os.path.abspath(model_path))
    if os.path.basename(folder) == "checkpoints":
        folder = os.path.dirname(folder)
    return folder
