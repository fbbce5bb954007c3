"""The arm as a linear plant: its operating point, output maps and zero-order-hold model.

For target joint angles ``theta*`` the arm rests at ``x* = [q*, 0]`` with ``q*`` =
:meth:`FlexArmModel.static_equilibrium` (the elastic shape under gravity with the joints held)
and the joints need the holding torque ``tau* = -f(q*, 0)[:2]`` (with ``qd = 0`` the equations
of motion ``M qdd = f + tau`` are in equilibrium exactly when the joint rows of ``f`` are
cancelled): :func:`operating_point`. :func:`discrete_plant` linearises the arm there
(:meth:`FlexArmModel.linearize`, exact complex-step Jacobians of ``xdot = f(x, tau)``) and
discretises it by zero-order hold at the control period (:func:`agents.linalg.zoh`; the env
holds each action for one period). :func:`output_matrices` maps a state deviation to the tip,
joint and deflection quantities controllers weight; :func:`observation_jacobian` does the same
for an env's observation function.

Only the public model API is used (:class:`FlexArmModel`, its layout, ``linearize``,
``static_equilibrium``, ``terms`` and :mod:`flexarm_env.dynamics.kinematics`); nothing here
re-derives physics. The LQR (:mod:`agents.lqr`), the torque-limited bound
(:mod:`agents.bound`) and the PD baseline (:mod:`agents.baselines`) share it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from agents.linalg import zoh

__all__ = [
    "DiscretePlant",
    "OperatingPoint",
    "discrete_plant",
    "observation_jacobian",
    "operating_point",
    "output_matrices",
]


@dataclass(frozen=True, eq=False)
class OperatingPoint:
    """The arm at rest at joint angles ``theta`` under gravity.

    Attributes
    ----------
    theta : ndarray (2,)
        Joint angles [rad].
    state : ndarray (nx,)
        ``[q*, 0]`` with ``q*`` from :meth:`FlexArmModel.static_equilibrium`.
    torque : ndarray (2,)
        Holding torque [N m], ``-f(q*, 0)[:2]``.
    """

    theta: np.ndarray
    state: np.ndarray
    torque: np.ndarray


def operating_point(model: Any, theta: Any) -> OperatingPoint:
    """Rest state and holding torque of ``model`` with the joints at ``theta`` (2,)."""
    th = np.array(theta, dtype=float).reshape(2)
    q = model.static_equilibrium(th)
    qd = np.zeros_like(q)
    _, f = model.terms(q[None], qd[None])
    return OperatingPoint(theta=th, state=np.concatenate([q, qd]), torque=-f[0, :2].real)


def output_matrices(model: Any, q: np.ndarray, step: float = 1e-7) -> dict[str, np.ndarray]:
    """Linear maps from a state deviation to the physical quantities that LQR weights.

    Returns a dict of ``(k, nx)`` matrices keyed like
    :class:`~agents.controller_config.LQRWeights`: ``tip`` (3, the Jacobian of tip B by central
    differences of :func:`~flexarm_env.dynamics.kinematics.tip_position` at ``q``),
    ``joint_angle``, ``joint_rate`` (2 each), ``inplane``, ``outplane``, ``twist`` and their
    ``*_rate`` (2 each, one row per link, in the order of
    :data:`flexarm_env.envs.core.DEFLECTION_LABELS`; tip deflections are linear in the elastic
    coordinates, :func:`~flexarm_env.dynamics.kinematics.tip_deflections`).
    """
    from flexarm_env.dynamics.kinematics import tip_deflections, tip_position

    nq = model.layout.nq
    nx = 2 * nq
    h = step * np.maximum(1.0, np.abs(q))
    dq = np.diag(h)
    tips = tip_position(model, np.concatenate([q + dq, q - dq]))
    J_tip = ((tips[:nq] - tips[nq:]) / (2.0 * h[:, None])).T
    d = tip_deflections(model, np.eye(nq))

    def pos(rows: np.ndarray) -> np.ndarray:
        out = np.zeros((rows.shape[0], nx))
        out[:, :nq] = rows
        return out

    def rate(rows: np.ndarray) -> np.ndarray:
        out = np.zeros((rows.shape[0], nx))
        out[:, nq:] = rows
        return out

    eye2 = np.zeros((2, nq))
    eye2[0, 0] = eye2[1, 1] = 1.0
    inplane, outplane, twist = (np.array(v) for v in (d.inplane, d.outplane, d.twist))
    return {
        "tip": pos(J_tip), "joint_angle": pos(eye2), "joint_rate": rate(eye2),
        "inplane": pos(inplane), "outplane": pos(outplane), "twist": pos(twist),
        "inplane_rate": rate(inplane), "outplane_rate": rate(outplane),
        "twist_rate": rate(twist),
    }


@dataclass(frozen=True, eq=False)
class DiscretePlant:
    """The arm linearised at rest at one operating point and discretised by zero-order hold.

    Attributes
    ----------
    point : OperatingPoint
    A, B : ndarray
        Continuous-time Jacobians at the operating point (:meth:`FlexArmModel.linearize`).
    Ad, Bd : ndarray
        Their zero-order-hold discretisation at ``dt`` (:func:`agents.linalg.zoh`).
    dt : float
    """

    point: OperatingPoint
    A: np.ndarray
    B: np.ndarray
    Ad: np.ndarray
    Bd: np.ndarray
    dt: float


def discrete_plant(model: Any, theta: Any, dt: float) -> DiscretePlant:
    """:class:`DiscretePlant` of the arm at rest at joint angles ``theta`` (2,)."""
    point = operating_point(model, theta)
    A, B = model.linearize(point.state, point.torque)
    Ad, Bd = zoh(A, B, dt)
    return DiscretePlant(point=point, A=A, B=B, Ad=Ad, Bd=Bd, dt=float(dt))


def observation_jacobian(observe: Callable[[np.ndarray, np.ndarray], np.ndarray],
                         state: np.ndarray, theta: np.ndarray, target_size: float = 1e-2
                         ) -> np.ndarray:
    """Jacobian ``dy/dx (p, nx)`` of an observation function by central differences.

    ``observe(states (B, nx), target_theta (B, 2)) -> (B, p)`` may return float32: each state
    direction's step is sized (two passes) so that it moves the observation by about
    `target_size` (in observation units), far above float32 rounding and small enough that the
    curvature error is negligible.
    """
    x0 = np.asarray(state, dtype=float)
    nx = x0.size
    targets = np.broadcast_to(np.asarray(theta, dtype=float), (2 * nx, 2))
    h = np.full(nx, 1e-4)
    for _ in range(2):
        dx = np.diag(h)
        y = np.asarray(observe(np.concatenate([x0 + dx, x0 - dx]), targets), dtype=float)
        dy = (y[:nx] - y[nx:]) / 2.0  # (nx, p): change per step
        size = np.max(np.abs(dy), axis=1)
        new_h = np.where(size > 0, h * target_size / np.maximum(size, 1e-300), h)
        h = np.clip(new_h, 1e-9, 1e-2)
    dx = np.diag(h)
    y = np.asarray(observe(np.concatenate([x0 + dx, x0 - dx]), targets), dtype=float)
    return ((y[:nx] - y[nx:]) / (2.0 * h[:, None])).T
