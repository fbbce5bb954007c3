"""The env's stepping path against the full finite-element model: the reference trajectories.

An episode of a registered env is run under a controller (full-state LQR by default) and its
joint torques recorded. The same arm as a full FE model (no modal reduction, a finer mesh) is
then driven by the recorded torques (zero-order hold) from the same physical start, one
control period at a time with Radau at a tight tolerance (the damped full model is far too
stiff for DOP853: ~1e6 right-hand sides a period). The compared outputs are the joint angles,
tip B and the six tip deflections and twists.

The start (:data:`EPISODES`): ``reach`` starts from the static shape at the start angles,
which the full model computes itself. ``suppress`` starts from the env's own released shape,
mapped onto the full mesh (:func:`~flexarm_env.dynamics.kinematics.transfer_state`; its tip
deflections agree with the env's to 1e-9 m, its twist to 0.1 %): the release shape is the
least-strain-energy shape within each model's own coordinates, and the reduced basis, which
lacks the static tip-load shapes, releases a different one (link 1 out of plane -7.8e-4 m
against the full model's -6.4e-4 m for the same tip displacements).

``python tests/full_model_reference.py`` regenerates ``tests/data/full_model_reference.npz``
(``--task suppress`` regenerates that episode alone: 18 min for its 3 s on the 2-core machine
beside another job, up to an hour an episode on a loaded one; the two are independent and can
run in parallel); ``tests/test_env_full_model.py`` compares
the env against it and checks that the stored file still matches a fresh run of the same
integration over its first periods.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parent / "data" / "full_model_reference.npz"

#: The recorded episodes: (env id, task, reset seed, duration [s], start: ``"own"`` the
#: full model's own draw of the episode's start, ``"env"`` the env's start mapped onto the
#: full mesh).
EPISODES = (("FlexArm2BT-v0", "reach", 3, 3.0, "own"),
            ("FlexArm2BT-v0", "suppress", 4, 3.0, "env"))
#: The reference: elements a link of the full FE model, Radau's rtol and atol.
ELEMENTS, RTOL, ATOL = 8, 1e-9, 1e-11


def outputs(model, states: np.ndarray) -> np.ndarray:
    """``(T, 11)``: theta1, theta2, tip B (x, y, z), the six tip deflections and twists."""
    from flexarm_env.dynamics.kinematics import tip_position
    from flexarm_env.envs.physics import deflection_matrix

    q = states[:, :model.nq]
    return np.hstack([q[:, :2], tip_position(model, q), q @ deflection_matrix(model).T])


def record_episode(env_id: str, task: str, seed: int, duration: float):
    """Run the env under full-state LQR: ``(torques (T, 2), env outputs (T + 1, 11), target,
    the env's model, its start state)``.

    The episode is not cut short by termination: the torques of a terminated episode would
    not be what the controller does next.
    """
    import gymnasium as gym

    import flexarm_env  # noqa: F401  (registers the env ids)
    from agents.lqr import FullStateLQR

    env = gym.make(env_id, task=task).unwrapped
    env.reset(seed=seed)
    lqr = FullStateLQR.from_env(env)
    steps = int(round(duration / env.dt))
    states, torques = [env.get_state().copy()], []
    for _ in range(steps):
        action, _ = lqr.predict(None)
        action = np.clip(np.asarray(action, dtype=float).reshape(2), -1.0, 1.0)
        torques.append(action * env.torque_limits)
        env.step(action)
        states.append(env.get_state().copy())
    return (np.array(torques), outputs(env.model, np.array(states)), np.asarray(env.target),
            env.model, states[0])


def full_arm(env_id: str, task: str = "reach"):
    """``(arm, settings)``: the env's arm as the reference's full FE model, its settings."""
    import gymnasium as gym

    import flexarm_env  # noqa: F401

    env = gym.make(env_id, task=task).unwrapped
    return env.core.arm.with_discretization(modes=None, elements_per_link=ELEMENTS), env.settings


def full_model_start(env_id: str, task: str, seed: int, start: str = "own",
                     env_model=None, env_state: np.ndarray | None = None):
    """``(model, state)``: the full FE model and its state at the start of the env's episode
    `seed`: drawn as the env draws it, by the env's core on the full arm (`start` ``"own"``),
    or the env's own start `env_state` of `env_model` mapped onto the full mesh (``"env"``)."""
    import dataclasses

    from flexarm_env.dynamics.kinematics import transfer_state
    from flexarm_env.dynamics.model import FlexArmModel
    from flexarm_env.envs.core import FlexArmCore

    arm, settings = full_arm(env_id, task)
    if start == "env":
        model = FlexArmModel(arm)
        return model, transfer_state(env_model, model, env_state)
    if start != "own":
        raise ValueError(f"start must be 'own' or 'env', got {start!r}")
    # The core only draws the start here; one substep spares it sizing a fixed step for the
    # damped full model (which would need ~2e5 a period).
    core = FlexArmCore(arm, dataclasses.replace(settings, substeps=1))
    state, _ = core.sample(np.random.default_rng(seed), core.parse_options(None))
    return core.model, state


def full_model_run(model, x0: np.ndarray, torques: np.ndarray, dt: float,
                   progress: bool = True) -> np.ndarray:
    """States ``(len(torques) + 1, nx)`` of the full FE `model` from `x0`, each torque held
    over one period `dt`: Radau (the damped full model has real eigenvalues near -5e7 1/s,
    so an explicit scheme would take ~1e5 steps a period), restarted every period."""
    from flexarm_env.dynamics.integrate import simulate

    states = [np.asarray(x0, dtype=float)]
    start = time.perf_counter()
    for k, tau in enumerate(np.asarray(torques, dtype=float)):
        traj = simulate(model, dt, x0=states[-1], torque=lambda t, tau=tau: tau,
                        method="Radau", rtol=RTOL, atol=ATOL, dt_out=dt)
        states.append(traj.states[-1])
        if progress and (k + 1) % 25 == 0:
            print(f"  {k + 1}/{len(torques)} periods, {time.perf_counter() - start:.0f} s",
                  flush=True)
    return np.array(states)


def full_model(env_id: str):
    """The env's arm as the reference's full FE model."""
    from flexarm_env.dynamics.model import FlexArmModel

    return FlexArmModel(full_arm(env_id)[0])


def generate(path: Path = DATA, tasks: tuple[str, ...] | None = None) -> None:
    """Record the episodes of :data:`EPISODES` (those of `tasks`, default all) and write the
    reference file (keeping the other episodes of an existing one)."""
    data = {}
    if tasks is not None and path.is_file():
        with np.load(path) as old:
            data = {key: old[key] for key in old.files}
    for env_id, task, seed, duration, start in EPISODES:
        if tasks is not None and task not in tasks:
            continue
        torques, _, target, env_model, env_state = record_episode(env_id, task, seed, duration)
        model, x0 = full_model_start(env_id, task, seed, start, env_model, env_state)
        began = time.perf_counter()
        states = full_model_run(model, x0, torques, duration / len(torques))
        print(f"{task}: full model {time.perf_counter() - began:.0f} s", flush=True)
        data[f"{task}_torques"] = torques
        data[f"{task}_start"] = x0
        data[f"{task}_full"] = outputs(model, states)
        data[f"{task}_target"] = target
    data["episodes"] = np.array([f"{e}:{t}:{s}:{d}:{start}" for e, t, s, d, start in EPISODES])
    data["reference"] = np.array([f"full FE model, {ELEMENTS} elements a link, Radau "
                                  f"rtol {RTOL:g} atol {ATOL:g}, torques held a period"])
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **data)
    print(f"wrote {path}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DATA, help="the .npz to write")
    parser.add_argument("--task", action="append", choices=sorted({e[1] for e in EPISODES}),
                        help="regenerate only this episode (repeatable), keeping the others "
                             "of --out")
    args = parser.parse_args(argv)
    generate(args.out, None if args.task is None else tuple(args.task))
    return 0


if __name__ == "__main__":
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    raise SystemExit(main())
