"""A network distilled from MPC: behaviour cloning with DAgger on the batched env.

Usage::

    python -m agents.distill --task reach --iterations 8 --arms 32 --seed 0 \\
        --out runs/distill_reach [--frame-stack 4] [--force]

The expert is full-state MPC (:class:`agents.mpc.MPCPolicy`, privileged); the student is the
actor of an SB3 PPO ``MlpPolicy`` that sees only the observations: the last ``--frame-stack``
observations, each normalised by fixed ``VecNormalize`` statistics (the mean and variance of
the expert's own episodes, iteration 0), zero-filled at an episode's start. One observation is
not the state (a linear fit from it explains 8 % of the variance of link 2's second in-plane
bending coordinate and 3 % of its rate over an MPC rollout), and a memoryless student of
full-state MPC failed (6-12 % ``reach`` success against MPC's 94 %, ``docs/results.md``); four
frames make the state observable, the way the Kalman filter of ``lqr-output`` does.

DAgger (Ross, Gordon and Bagnell, "A reduction of imitation learning and structured prediction
to no-regret online learning", AISTATS 2011): iteration ``i`` runs one episode on each of
``--arms`` arms of the natively batched env, executing the expert's action with probability
``beta^i`` and the student's otherwise (``beta`` = ``--beta``; iteration 0 is the expert
alone), labels *every* visited state with the expert's action, adds the pairs to the data set,
and refits the student's mean action to all the data so far (mean squared error, Adam, cosine
learning-rate decay over ``--epochs``; the last iteration fits ``3 x --epochs``). Iteration
``i`` uses episode seeds ``seed + 1000 i + arm``; keep them away from the evaluation seeds.

With ``--residual lqr`` the student is a residual on the full-state LQR baseline, the policy
``python -m agents.train --residual lqr`` trains (:mod:`agents.residual`, scale 1, no fade):
it is fitted to ``clip(a_MPC - a_LQR, -1, 1)``, the residual that makes
``clip(a_LQR + r, -1, 1)`` MPC's action (exactly, unless the two differ by more than the
action range), and its own rollouts apply ``clip(a_LQR + r, -1, 1)``. Its run folder records
the residual (``config.yaml``; zoo's ``env_wrapper``), so ``agents.evaluate`` and rl_zoo3's
``enjoy`` run it on LQR.

With ``--plants YAML ...`` the iterations cycle over arms: iteration ``i`` collects on arm
``i % (1 + the number of plants)``, arm 0 being the env's own (so the normalisation comes
from it) and each arm with its own MPC (and LQR), designed on it: the expert knows each
plant, the student has to serve all of them from the observations (a form of domain
randomisation over a fixed set of arms). The env id, its settings and the saved run are the
env's own.

Outputs in ``--out``: ``model.zip`` (an SB3 PPO model), ``vecnormalize.pkl`` (its observation
statistics), ``<env id>/config.yml`` (``frame_stack`` and ``normalize``, the hyperparameters
rl_zoo3 saves beside a model; with ``--residual``, its ``env_wrapper`` too), ``config.yaml``
(algorithm, env id, task, seed and residual, as :mod:`agents.train` records them, so
``agents.seeds`` aggregates distilled runs) and ``distill.json``
(settings, the data set size, loss, rollout success and wall times of each iteration).
``python -m agents.evaluate --policy ppo:DIR`` runs the student like any trained agent (it
applies the statistics and the frame stack), and ``python -m agents.train --init-from DIR``
fine-tunes it by RL (with ``--residual lqr`` for a residual student).

Written by hand because the libraries that offer DAgger (the ``imitation`` package) wrap
Gymnasium envs one step at a time, while the expert here reads the batched env's privileged
state and labels all arms in one call.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from agents.cliutils import OneLineErrorParser

__all__ = ["build_parser", "collect", "distill", "main", "save_student", "stacked_inputs"]

OUTPUT_FILES = ("model.zip", "vecnormalize.pkl", "distill.json", "config.yaml")
#: Floor of the observation variance of the normalisation: entries the expert's episodes
#: barely move (the scaled observation is O(1)) are not blown up into noise.
MIN_OBS_VARIANCE = 1e-4


def _spaces_env(task: str, env_id: str) -> Any:
    """A one-arm SB3 VecEnv of `env_id` and `task` (for spaces and the normaliser)."""
    import gymnasium as gym

    from flexarm_env.envs.sb3 import FlexArmSB3VecEnv

    return FlexArmSB3VecEnv(1, **{**gym.spec(env_id).kwargs, "task": task})


def _student(task: str, env_id: str, seed: int, net_arch: Sequence[int],
             frame_stack: int = 1) -> Any:
    """A fresh SB3 PPO model whose actor is the student (observations stacked
    `frame_stack` times)."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecFrameStack

    spaces_env = VecFrameStack(_spaces_env(task, env_id), frame_stack)
    model = PPO("MlpPolicy", spaces_env, seed=seed, device="cpu", verbose=0,
                policy_kwargs={"net_arch": {"pi": list(net_arch), "vf": [64, 64]},
                               "activation_fn": torch.nn.ReLU, "log_std_init": -2.0})
    spaces_env.close()
    return model


def _normalizer(task: str, env_id: str, observations: np.ndarray) -> Any:
    """A frozen ``VecNormalize`` with the mean and (floored) variance of `observations`."""
    from stable_baselines3.common.vec_env import VecNormalize

    norm = VecNormalize(_spaces_env(task, env_id), training=False, norm_obs=True,
                        norm_reward=False)
    norm.obs_rms.mean = observations.mean(axis=0).astype(np.float64)
    norm.obs_rms.var = np.maximum(observations.var(axis=0), MIN_OBS_VARIANCE)
    norm.obs_rms.count = float(len(observations))
    return norm


def _mean_action(model: Any, obs: Any) -> Any:
    """The student's mean action (the deterministic one before clipping), differentiable."""
    features = model.policy.extract_features(obs, model.policy.pi_features_extractor)
    return model.policy.action_net(model.policy.mlp_extractor.forward_actor(features))


def stacked_inputs(observations: np.ndarray, normalizer: Any, frame_stack: int) -> np.ndarray:
    """The student's inputs ``(T, n, frame_stack * d)`` for episodes that all start at step 0:
    what :meth:`agents.evaluate.SB3Agent.inputs` feeds the model at each step of
    ``observations (T, n, d)`` (normalised, the last `frame_stack` side by side, oldest first,
    zeros before the start)."""
    from agents.evaluate import SB3Agent

    feeder = SB3Agent(None, normalizer, frame_stack=frame_stack)
    n = observations.shape[1]
    return np.array([feeder.inputs(obs, np.full(n, t == 0))
                     for t, obs in enumerate(observations)])


def collect(expert: Any, student: Any, venv: Any, seed: int, beta: float,
            rng: np.random.Generator, apply: Any = None
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, float]]:
    """One episode on every arm of `venv`: executed actions from the expert with probability
    `beta`, else from `student` (a ``predict`` policy on the raw observations, or None when
    `beta` is 1), each passed through `apply` (actions ``(n, 2)`` -> the env's actions; the
    residual law for a residual student, by default the identity). Returns the observations
    ``(T, n, d)``, the expert's labels ``(T, n, 2)``, the mask of the steps each arm was still
    in its episode ``(T, n)`` and episode statistics (success and termination rates)."""
    n = venv.num_envs
    obs, _ = venv.reset(seed=seed)
    active = np.ones(n, dtype=bool)
    start = np.ones(n, dtype=bool)
    observations, labels, masks = [], [], []
    success = np.zeros(n, dtype=bool)
    terminated_any = np.zeros(n, dtype=bool)
    for _ in range(int(venv.unwrapped.max_episode_steps)):
        label, _ = expert.predict(obs, None, start)
        label = np.asarray(label, dtype=np.float32)
        observations.append(obs.copy())
        labels.append(label.copy())
        masks.append(active.copy())
        if beta >= 1.0:
            act = label
        else:
            own, _ = student.predict(obs, None, start)
            act = np.where((rng.random(n) < beta)[:, None], label, own)
        if apply is not None:
            act = apply(act)
        start = np.zeros(n, dtype=bool)
        obs, _, terminated, truncated, info = venv.step(np.asarray(act, dtype=np.float32))
        success[active] = np.asarray(info["is_success"], dtype=bool)[active]
        terminated_any |= active & terminated
        active &= ~(terminated | truncated)
        if not active.any():
            break
    stats = {"success_rate": float(np.mean(success & ~terminated_any)),
             "terminated_rate": float(np.mean(terminated_any))}
    return np.array(observations), np.array(labels), np.array(masks), stats


class ResidualLabels:
    """The expert's action as a residual on LQR: ``predict`` returns
    ``clip(a_expert - a_LQR, -1, 1)`` for the arms' current states (the label of a residual
    student, see the module docstring)."""

    def __init__(self, expert: Any, law: Any):
        self.expert, self.law = expert, law

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        action, state = self.expert.predict(observation, state, episode_start)
        base = self.law.lqr.act(*self.law.lqr.state_source())
        return np.clip(np.asarray(action, dtype=np.float64) - base, -1.0, 1.0), state


def _fit(model: Any, X: np.ndarray, Y: np.ndarray, epochs: int, batch: int, lr: float,
         rng: np.random.Generator) -> float:
    """Refit the student's mean action to the labels (Adam, cosine decay of the learning rate
    over the epochs); returns the final epoch's mean loss."""
    import torch

    params = (list(model.policy.mlp_extractor.policy_net.parameters())
              + list(model.policy.action_net.parameters()))
    optimiser = torch.optim.Adam(params, lr=lr)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimiser, epochs)
    Xt = torch.as_tensor(X, dtype=torch.float32)
    Yt = torch.as_tensor(Y, dtype=torch.float32)
    loss_sum = 0.0
    for _ in range(epochs):
        order = torch.as_tensor(rng.permutation(len(X)))
        loss_sum = 0.0
        for i in range(0, len(X), batch):
            idx = order[i: i + batch]
            loss = torch.mean((_mean_action(model, Xt[idx]) - Yt[idx]) ** 2)
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            loss_sum += float(loss.detach()) * len(idx)
        schedule.step()
    return loss_sum / len(X)


def distill(task: str, env_id: str = "FlexArm2BT-v0", iterations: int = 8, arms: int = 32,
            seed: int = 0, beta: float = 0.5, epochs: int = 20, batch: int = 256,
            lr: float = 1e-3, net_arch: Sequence[int] = (256, 256), frame_stack: int = 4,
            residual: str | None = None, plants: Sequence[Any] = (),
            verbose: bool = True) -> tuple[Any, Any, dict[str, Any]]:
    """Run DAgger; returns the student (an SB3 PPO model), its ``VecNormalize`` and the
    record of the run. `residual` ``"lqr"``: the student is a residual on LQR. `plants` (arm
    configs or their YAML paths): iteration ``i`` runs on arm ``i % (1 + len(plants))``, 0
    being the env's own, each with its own MPC (and LQR), designed on it."""
    import gymnasium as gym
    import torch
    from tqdm.auto import tqdm

    import flexarm_env  # noqa: F401 - registers the ids
    from agents.controller_config import load_controller_config
    from agents.evaluate import SB3Agent
    from agents.mpc import MPCPolicy, load_mpc_config

    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    if residual is not None:
        from agents.residual import RESIDUALS, ResidualLaw, baseline_lqr

        if residual not in RESIDUALS:
            raise ValueError(f"residual must be one of {RESIDUALS}, got {residual!r}")
    arms_of: list[tuple[Any, Any, Any, Any]] = []  # (venv, expert, apply, mpc) by plant
    for plant in (None, *plants):
        venv = gym.make_vec(env_id, num_envs=arms, vectorization_mode="vector_entry_point",
                            task=task, **({} if plant is None else {"config": plant}))
        mpc = MPCPolicy.from_env(venv, load_controller_config(env_id), load_mpc_config(env_id))
        expert, apply = mpc, None
        if residual is not None:
            apply = ResidualLaw(baseline_lqr(venv, env_id))
            expert = ResidualLabels(mpc, apply)
        arms_of.append((venv, expert, apply, mpc))
    student = _student(task, env_id, seed, net_arch, frame_stack)
    normalizer, agent = None, None
    X = np.zeros((0, student.observation_space.shape[0]), dtype=np.float32)
    Y = np.zeros((0, 2), dtype=np.float32)
    record: dict[str, Any] = {
        "env_id": env_id, "task": task, "iterations": iterations, "arms": arms, "seed": seed,
        "beta": beta, "epochs": epochs, "batch": batch, "lr": lr, "net_arch": list(net_arch),
        "frame_stack": frame_stack, "residual": residual,
        "plants": [str(plant) for plant in plants], "history": []}
    started = time.perf_counter()
    for i in tqdm(range(iterations), desc=f"DAgger {task}", disable=not verbose):
        t0 = time.perf_counter()
        venv, expert, apply, _ = arms_of[i % len(arms_of)]
        obs, labels, mask, stats = collect(expert, agent, venv, seed + 1000 * i, beta**i, rng,
                                         apply)
        t1 = time.perf_counter()
        if normalizer is None:  # fixed from the expert's own episodes on
            normalizer = _normalizer(task, env_id, obs[mask])
            agent = SB3Agent(student, normalizer, frame_stack=frame_stack)
        X = np.concatenate([X, stacked_inputs(obs, normalizer, frame_stack)[mask]])
        Y = np.concatenate([Y, labels[mask]])
        loss = _fit(student, X, Y, epochs * (3 if i == iterations - 1 else 1), batch, lr, rng)
        entry = {"iteration": i, "plant": i % len(arms_of), "beta": beta**i,
                 "samples": int(len(X)), "loss": loss,
                 "collect_s": t1 - t0, "fit_s": time.perf_counter() - t1, **stats}
        if residual is not None:  # labels at the clip: MPC and LQR differ by the full range
            entry["clipped_labels"] = float(np.mean(np.abs(labels[mask]) >= 1.0))
        record["history"].append(entry)
        if verbose:
            tqdm.write(f"iteration {i}: beta {beta**i:.3f}, rollout success "
                       f"{stats['success_rate']:.2f}, terminated {stats['terminated_rate']:.2f}, "
                       f"{len(X)} samples, loss {loss:.2e}")
    record["wall_time_s"] = time.perf_counter() - started
    record["expert_fallbacks"] = sum(int(mpc.law.fallbacks) for *_, mpc in arms_of)
    for venv, *_ in arms_of:
        venv.close()
    return student, normalizer, record


def save_student(out: str, env_id: str, student: Any, normalizer: Any,
                 record: dict[str, Any]) -> None:
    """Write the outputs (see the module docstring) into `out`."""
    import yaml

    from agents.run_folder import RunPaths

    paths = RunPaths(out, env_id)
    os.makedirs(paths.zoo_params, exist_ok=True)
    student.save(os.path.join(out, "model.zip"))
    normalizer.save(os.path.join(out, "vecnormalize.pkl"))
    hyperparams: dict[str, Any] = {"frame_stack": int(record["frame_stack"]),
                                   "normalize": "{'norm_obs': True, 'norm_reward': False}"}
    if record.get("residual"):
        hyperparams["env_wrapper"] = [{"agents.residual.ResidualLQR": {"scale": 1.0}}]
    run = {"algo": "ppo", "env_id": env_id, "seed": int(record["seed"]),
           "residual": record.get("residual"), "residual_scale": 1.0, "residual_fade": None,
           "env_kwargs": {"task": record["task"]}, "made_by": "agents.distill"}
    with open(paths.config, "w", encoding="utf-8") as stream:
        yaml.safe_dump(run, stream, sort_keys=False)
    with open(paths.zoo_config, "w", encoding="utf-8") as stream:
        yaml.safe_dump(hyperparams, stream)
    with open(os.path.join(out, "distill.json"), "w", encoding="utf-8") as stream:
        json.dump(record, stream, indent=2)
        stream.write("\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineErrorParser(
        prog="python -m agents.distill",
        description="Distil full-state MPC into an observation-only network by DAgger on the "
                    "batched FlexArm env; writes an SB3 PPO model.zip that agents.evaluate "
                    "runs as ppo:DIR.")
    parser.add_argument("--task", choices=("reach", "suppress"), default="reach")
    parser.add_argument("--env", default="FlexArm2BT-v0", help="env id (default %(default)s)")
    parser.add_argument("--iterations", type=int, default=8, help="DAgger iterations")
    parser.add_argument("--arms", type=int, default=32, help="episodes an iteration")
    parser.add_argument("--seed", type=int, default=0, help="episode seeds seed + 1000 i + arm")
    parser.add_argument("--beta", type=float, default=0.5,
                        help="expert share of executed actions decays as beta^iteration")
    parser.add_argument("--epochs", type=int, default=20,
                        help="epochs a refit (the last iteration: 3x)")
    parser.add_argument("--frame-stack", type=int, default=4,
                        help="observations the student sees, the newest last")
    parser.add_argument("--net-arch", type=int, nargs="+", default=[256, 256],
                        help="hidden layer sizes of the actor")
    parser.add_argument("--lr", type=float, default=1e-3, help="Adam learning rate")
    parser.add_argument("--residual", choices=("lqr",),
                        help="distil a residual on this controller's action (scale 1, no fade)")
    parser.add_argument("--plants", nargs="+", default=[], metavar="YAML",
                        help="other arm configs to collect on: iteration i runs on arm "
                             "i %% (1 + the number of plants), 0 the env's own; MPC (and LQR) "
                             "designed on each")
    parser.add_argument("--out", required=True, metavar="DIR", help="output folder")
    parser.add_argument("--force", action="store_true", help="overwrite an existing model")
    parser.add_argument("--torch-threads", type=int, default=1,
                        help="torch.set_num_threads (default %(default)s; 0: torch's default)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    checks = [(args.iterations >= 1, "--iterations must be >= 1"),
              (args.arms >= 1, "--arms must be >= 1"),
              (0.0 <= args.beta <= 1.0, "--beta must lie in [0, 1]"),
              (args.epochs >= 1, "--epochs must be >= 1"),
              (args.frame_stack >= 1, "--frame-stack must be >= 1"),
              (args.lr > 0, "--lr must be > 0"),
              (all(w >= 1 for w in args.net_arch), "--net-arch sizes must be >= 1")]
    for ok, message in checks:
        if not ok:
            print(f"python -m agents.distill: error: {message}", file=sys.stderr)
            return 2
    existing = [f for f in OUTPUT_FILES if os.path.exists(os.path.join(args.out, f))]
    if existing and not args.force:
        print(f"python -m agents.distill: error: {os.path.join(args.out, existing[0])} "
              "exists; pass --force to overwrite", file=sys.stderr)
        return 2
    import torch

    if args.torch_threads > 0:
        torch.set_num_threads(args.torch_threads)
    try:
        student, normalizer, record = distill(
            args.task, args.env, args.iterations, args.arms, args.seed, args.beta, args.epochs,
            lr=args.lr, net_arch=args.net_arch, frame_stack=args.frame_stack,
            residual=args.residual, plants=args.plants)
    except (ValueError, OSError) as exc:
        print(f"python -m agents.distill: error: {exc}", file=sys.stderr)
        return 2
    record["command"] = "python -m agents.distill " + " ".join(sys.argv[1:] if argv is None
                                                              else argv)
    save_student(args.out, args.env, student, normalizer, record)
    print(f"wrote {os.path.join(args.out, 'model.zip')} ({record['wall_time_s']:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
