"""The env's stepping path against the full finite-element model: the reference trajectories.

An episode of a registered env is run under a controller (full-state LQR by default) and its
joint torques recorded. The same arm as a full FE model (no modal reduction, a finer mesh, the
same physical start: the static shape at the start angles and, for ``suppress``, the same
released tip displacements, each computed by that model) is then driven by the recorded
torques (zero-order hold), one control period at a time with Radau at a tight tolerance (the
damped full model is far too stiff for DOP853: ~1e6 right-hand sides a period). The compared
outputs are the joint angles, tip B and the six tip deflections and twists.

``python tests/full_model_reference.py`` regenerates ``tests/data/full_model_reference.npz``
(about an hour an episode on a loaded 2-core machine with the geometric stiffening; the two
episodes are independent and can run in parallel); ``tests/test_env_full_model.py`` compares
the env against it and checks that the stored file still matches a fresh run of the same
integration over its first periods.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parent / "data" / "full_model_reference.npz"

#: The recorded episodes: (env id, task, reset seed, duration [s]). ``suppress`` is shorter:
#: its released vibration makes Radau take ~12 s a period on the full model with the geometric
#: stiffening (measured on the loaded 2-core machine), against ~9 s for ``reach``.
EPISODES = (("FlexArm2BT-v0", "reach", 3, 3.0), ("FlexArm2BT-v0", "suppress", 4, 2.0))
#: The reference: elements a link of the full FE model, Radau's rtol and atol.
ELEMENTS, RTOL, ATOL = 8, 1e-9, 1e-11


def outputs(model, states: np.ndarray) -> np.ndarray:
    """``(T, 11)``: theta1, theta2, tip B (x, y, z), the six tip deflections and twists."""
    from flexarm_env.dynamics.kinematics import tip_position
    from flexarm_env.envs.physics import deflection_matrix

    q = states[:, :model.nq]
    return np.hstack([q[:, :2], tip_position(model, q), q @ deflection_matrix(model).T])


def record_episode(env_id: str, task: str, seed: int, duration: float
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Run the env under full-state LQR: ``(torques (T, 2), env outputs (T + 1, 11), target)``.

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
    return np.array(torques), outputs(env.model, np.array(states)), np.asarray(env.target)


def full_arm(env_id: str, task: str = "reach"):
    """``(arm, settings)``: the env's arm as the reference's full FE model, its settings."""
    import gymnasium as gym

    import flexarm_env  # noqa: F401

    env = gym.make(env_id, task=task).unwrapped
    return env.core.arm.with_discretization(modes=None, elements_per_link=ELEMENTS), env.settings


def full_model_start(env_id: str, task: str, seed: int):
    """``(model, state)``: the full FE model and its state at the start of the env's episode
    `seed`, drawn as the env draws it (the env's core on the full arm)."""
    from flexarm_env.envs.core import FlexArmCore

    core = FlexArmCore(*full_arm(env_id, task))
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


def generate(path: Path = DATA) -> None:
    """Record every episode of :data:`EPISODES` and write the reference file."""
    data = {}
    for env_id, task, seed, duration in EPISODES:
        torques, _, target = record_episode(env_id, task, seed, duration)
        model, x0 = full_model_start(env_id, task, seed)
        start = time.perf_counter()
        states = full_model_run(model, x0, torques, duration / len(torques))
        print(f"{task}: full model {time.perf_counter() - start:.0f} s", flush=True)
        data[f"{task}_torques"] = torques
        data[f"{task}_start"] = x0
        data[f"{task}_full"] = outputs(model, states)
        data[f"{task}_target"] = target
    data["episodes"] = np.array([f"{e}:{t}:{s}:{d}" for e, t, s, d in EPISODES])
    data["reference"] = np.array([f"full FE model, {ELEMENTS} elements a link, Radau "
                                  f"rtol {RTOL:g} atol {ATOL:g}, torques held a period"])
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **data)
    print(f"wrote {path}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DATA, help="the .npz to write")
    args = parser.parse_args(argv)
    generate(args.out)
    return 0


if __name__ == "__main__":
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    raise SystemExit(main())
