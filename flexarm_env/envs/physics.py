"""The physics objects the FlexArm environments build once per arm and share.

:func:`shared_physics` builds, for one arm configuration, control period and substep count,
the :class:`~flexarm_env.dynamics.model.FlexArmModel`, the
:class:`~flexarm_env.dynamics.integrate.FixedStepper` that advances it one control period, and
the :class:`QuasiStaticShape` (the arm's rest shape under gravity, tabulated over the elbow
angle), and caches them, so many environments of one arm share them. The torque sizing
(:func:`default_torque_limits`) and the substep rule (:func:`auto_substeps`) are here too.
Nothing here derives dynamics; it only reads the model's outputs.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from flexarm_env.config import ArmConfig
from flexarm_env.dynamics.integrate import (
    DEFAULT_SCHEME,
    SCHEMES,
    FixedStepper,
    max_frequency,
    scheme,
    stable_substeps,
)
from flexarm_env.dynamics.kernel import njit
from flexarm_env.dynamics.kinematics import tip_deflections
from flexarm_env.dynamics.model import FlexArmModel

__all__ = [
    "QuasiStaticShape",
    "SharedPhysics",
    "auto_substeps",
    "default_torque_limits",
    "deflection_matrix",
    "max_frequency_over_elbow_angles",
    "shared_physics",
    "wrap_angle",
]

#: Elbow angles of the quasi-static table (1 degree apart over a full turn).
_STATIC_POINTS = 361


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped to ``[-pi, pi)``."""
    return np.remainder(angle + np.pi, 2.0 * np.pi) - np.pi


_wrap_scalar = njit(cache=True)(wrap_angle)


@njit(cache=True)
def _interpolate_rows(tables, angle, step, points):
    """Rows of ``tables (points, k)`` (a grid from -pi, `step` apart) interpolated linearly at
    the wrapped angles ``angle (B,)``: ``(B, k)``, NaN rows for NaN angles."""
    out = np.empty((angle.shape[0], tables.shape[1]))
    for b in range(angle.shape[0]):
        u = (_wrap_scalar(angle[b]) + np.pi) / step
        if not u >= 0.0:
            out[b, :] = np.nan
            continue
        i = min(int(u), points - 2)
        w = u - i
        for j in range(tables.shape[1]):
            lower = tables[i, j]
            out[b, j] = lower + w * (tables[i + 1, j] - lower)
    return out


def default_torque_limits(model: FlexArmModel, move_time: float = 1.0,
                          angle: float = 0.5 * np.pi) -> np.ndarray:
    """Joint torque limits [N m] for a bang-bang move of `angle` [rad] in `move_time` [s].

    The acceleration of such a move is ``alpha = 4 angle / move_time**2``. With the arm stretched
    out and undeformed (the largest inertia about joint 1), joint 1 needs ``M11 alpha``; joint 2
    needs the larger of ``M22 alpha`` (moving link 2 alone) and ``|M12| alpha`` (holding link 2
    straight while joint 1 accelerates). ``M`` is the model's mass matrix at ``q = 0``.
    """
    M = model.mass_matrix(np.zeros(model.nq))
    alpha = 4.0 * angle / move_time**2
    return np.array([M[0, 0] * alpha, max(M[1, 1], abs(M[0, 1])) * alpha])


def deflection_matrix(model: FlexArmModel) -> np.ndarray:
    """``C (6, nq)`` with ``C q`` the six tip quantities
    (:data:`flexarm_env.envs.core.DEFLECTION_LABELS`).

    Tip deflections and twists are linear in the elastic coordinates, so ``C qd`` are their
    rates.
    """
    d = tip_deflections(model, np.eye(model.nq))
    return np.array([*d.inplane, *d.outplane, *d.twist])


class QuasiStaticShape:
    """The arm's elastic shape at rest under gravity with the joints held, tabulated.

    With gravity along the joint axis (z) or none, the shape depends on the elbow angle only and
    is tabulated exactly (:meth:`FlexArmModel.static_equilibrium`, geometrically nonlinear) on a
    1 degree grid over a full turn and interpolated linearly (relative error ~1e-5 for the
    default arm). An in-plane gravity component also depends on ``theta1``; its response is
    superposed linearly from two more tables (responses to gravity along link 1's local x and
    y), which is exact to first order in the deformation.

    Parameters
    ----------
    model : FlexArmModel
    points : int
        Grid points over ``[-pi, pi]``.
    """

    def __init__(self, model: FlexArmModel, points: int = _STATIC_POINTS):
        self.model = model
        self.points = int(points)
        self._grid = np.linspace(-np.pi, np.pi, self.points)
        self._step = self._grid[1] - self._grid[0]
        g = np.asarray(model.gravity, dtype=float)
        g_xy = math.hypot(g[0], g[1])
        self._psi0 = math.atan2(g[1], g[0])
        tables = []
        if g_xy == 0.0:
            tables.append(self._table(model) if g[2] != 0.0 else None)
        else:
            cfg = model.config
            for gravity in ((0.0, 0.0, g[2]), (g_xy, 0.0, 0.0), (0.0, g_xy, 0.0)):
                if not any(gravity):
                    tables.append(None)
                    continue
                variant = FlexArmModel(cfg.replace(gravity=gravity),
                                       elements_per_link=model.elements_per_link,
                                       element=model.element, axial=model.axial,
                                       modes=model.modes, basis=model.basis)
                tables.append(self._table(variant))
        ne = model.nq - 2
        stacked = np.stack([np.zeros((self.points, ne)) if t is None else t for t in tables])
        C = deflection_matrix(model)[:, 2:]
        self._superposed = g_xy != 0.0
        # (points, k * n): the k tables side by side, so one row lookup serves all of them.
        self._tables = np.concatenate(list(stacked), axis=1)
        self._deflection_tables = np.concatenate(list(stacked @ C.T), axis=1)

    def _table(self, model: FlexArmModel) -> np.ndarray:
        theta = np.zeros((self.points, 2))
        theta[:, 1] = self._grid
        return model.static_equilibrium(theta)[:, 2:]

    def _interpolate(self, tables: np.ndarray, theta: np.ndarray) -> np.ndarray:
        # A contiguous column always: numba types one row's strided column as contiguous and
        # several rows' as not, and would compile a second specialisation.
        elbow = np.ascontiguousarray(theta[:, 1])
        values = _interpolate_rows(tables, elbow, self._step, self.points)  # (B, k * n)
        if not self._superposed:
            return values
        n = values.shape[1] // 3
        psi = self._psi0 - theta[:, 0]
        return (values[:, :n] + np.cos(psi)[:, None] * values[:, n:2 * n]
                + np.sin(psi)[:, None] * values[:, 2 * n:])

    def elastic(self, theta: np.ndarray) -> np.ndarray:
        """Elastic coordinates ``(B, nq - 2)`` at rest for joint angles ``theta (B, 2)``."""
        return self._interpolate(self._tables, np.atleast_2d(theta))

    def deflections(self, theta: np.ndarray) -> np.ndarray:
        """The six tip quantities ``(B, 6)`` of the quasi-static shape
        (:data:`~flexarm_env.envs.core.DEFLECTION_LABELS` order)."""
        return self._interpolate(self._deflection_tables, np.atleast_2d(theta))

    def coordinates(self, theta: np.ndarray) -> np.ndarray:
        """Generalised coordinates ``q (B, nq)`` at rest for ``theta (B, 2)``."""
        theta = np.atleast_2d(np.asarray(theta, dtype=float))
        return np.concatenate([theta, self.elastic(theta)], axis=1)


def max_frequency_over_elbow_angles(model: FlexArmModel, static: QuasiStaticShape) -> float:
    """Highest natural angular frequency [rad/s] (:func:`~flexarm_env.dynamics.integrate.
    max_frequency`) of the model linearised at rest (free joints) over elbow angles in
    ``[0, pi]``."""
    omega = 0.0
    for th2 in np.linspace(0.0, np.pi, 9):
        x = np.zeros(model.nx)
        x[: model.nq] = static.coordinates(np.array([[0.0, th2]]))[0]
        omega = max(omega, max_frequency(model, x))
    return omega


def auto_substeps(model: FlexArmModel, control_period: float, omega_max: float,
                  scheme_name: str = DEFAULT_SCHEME) -> int:
    """Substeps a control period of the explicit fixed-step scheme `scheme_name` (default
    :data:`~flexarm_env.dynamics.integrate.DEFAULT_SCHEME`): accurate at rest stretched out
    and stable everywhere.

    The larger of :func:`~flexarm_env.dynamics.integrate.stable_substeps` at the scheme's
    bound for damped arms (``omega h <= Tableau.damped_omega_h`` for the fastest mode at
    ``q = 0``: RK8's 2.5, phase and amplitude errors at most 1.6e-4 and 2.5e-4 a step, the
    latter a loss, which the arm's damping keeps from accumulating) and the count
    keeping ``omega_max h <= Tableau.max_omega_h`` (RK8's 3.8, inside its stability limit
    5.96) for `omega_max`, the fastest mode over elbow angles
    (:func:`max_frequency_over_elbow_angles`). A reduced model can have a stiff mode at some
    elbow angles that the straight arm lacks (the default arm's clamped basis had one at
    689 Hz at ``theta2 = 90`` deg; its coupled basis has none); the second rule keeps such a
    model stable.
    """
    tab = scheme(scheme_name)
    return max(stable_substeps(model, control_period, tab.damped_omega_h, tab.name),
               math.ceil(control_period * omega_max / tab.max_omega_h))


@dataclass(frozen=True, eq=False)
class SharedPhysics:
    """The objects built once per (arm, control period, substeps) and shared."""

    model: FlexArmModel
    stepper: FixedStepper
    static: QuasiStaticShape
    omega_max: float


@functools.lru_cache(maxsize=16)
def shared_physics(arm: ArmConfig, control_period: float, substeps: int | None,
                   integrator: str = DEFAULT_SCHEME) -> SharedPhysics:
    model = FlexArmModel(arm)
    static = QuasiStaticShape(model)
    omega = max_frequency_over_elbow_angles(model, static)
    if substeps is None and integrator in SCHEMES:
        substeps = auto_substeps(model, control_period, omega, integrator)
    stepper = FixedStepper(model, control_period, substeps=substeps, scheme_name=integrator)
    return SharedPhysics(model, stepper, static, omega)
