"""Linear model-predictive control of the flexible arm within the torque limits (OSQP).

At every control period the controller solves, for the current state ``x`` (or its Kalman
estimate) and the target joint angles ``theta*``,

.. math::

    \\min_{a_0..a_{H-1} \\in [-1, 1]^2} \\; \\sum_{k=1}^{H-1} e_k^T Q_c e_k + e_H^T X_c e_H
    + \\sum_{k=0}^{H-1} (\\tau_k - \\tau^*)^T R (\\tau_k - \\tau^*), \\qquad
    \\tau_k = \\tau_{max} \\odot a_k,

on the prediction

``e_{k+1} = Ad_c e_k + Bd_c tau_k + w``,  ``w = (Ad_c - I)(x* - x_c) - Bd_c tau_c``,

with ``e = x - x*`` the deviation from the target's rest state ``x*`` (joint-angle errors
wrapped; ``tau*`` its holding torque) and ``Ad_c``, ``Bd_c`` the zero-order-hold
discretisation of the arm linearised at rest at an operating point ``c`` (rest state ``x_c``,
holding torque ``tau_c``; :func:`agents.plant.discrete_plant`). The operating point follows the
arm (linear time-varying MPC): the point of a grid of spacing ``linearization_step`` nearest
the current joint angles, and the target itself within ``target_radius`` of it. ``Q_c``, ``R``
are the LQR weights there (:func:`agents.plant.weight_matrices`) and ``X_c`` the solution of
its discrete algebraic Riccati equation (:func:`agents.lqr.design_lqr`), the unconstrained LQR
cost-to-go, as terminal cost. Only the first action is applied.

The horizon is condensed into a dense QP in the ``2 H`` normalised actions, box-constrained
only, and solved by OSQP (``osqp``), warm-started from the previous solution shifted by one
step. The condensed matrices and the OSQP workspace of an operating point serve every target
(the target enters the linear term only), so they are built once; on arms whose dynamics do
not depend on ``theta1`` (gravity along the joint axes, as in the default env) the grid is
one-dimensional and built at construction, and an action away from the target costs one OSQP
solve. A target's own QP is built with its LQR design, at the first action of its episode.

Consequences a test checks: near the target with the limits inactive, MPC's first action equals
LQR's (the terminal cost makes the finite horizon exact); every action lies within the limits;
a solve that OSQP does not report as solved, or that returns non-finite numbers, is replaced by
the saturated LQR action and counted (:attr:`MPCLaw.fallbacks`).

Two policies expose SB3's ``predict``: :class:`MPCPolicy` (privileged: it reads the full model
state, like :class:`agents.lqr.FullStateLQR`) and :class:`OutputFeedbackMPC` (the same solve on
the steady-state Kalman estimate of :class:`agents.lqr.OutputFeedbackLQR`). Settings come from
``configs/mpc.yaml`` keyed by env id.

Only the public model API is used (through :mod:`agents.plant` and :mod:`agents.lqr`); nothing
here re-derives physics.
"""

from __future__ import annotations

import math
import os
import time
from collections import OrderedDict
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from agents.controller_config import ControllerConfig, LQRWeights
from agents.lqr import FullStateLQR, LQRSolution, OutputFeedbackLQR
from flexarm_env.config import CONFIG_DIR, ConfigError, dataclass_from_mapping

__all__ = [
    "DEFAULT_MPC_CONFIG",
    "MPCConfig",
    "MPCLaw",
    "MPCPolicy",
    "OutputFeedbackMPC",
    "SolverSettings",
    "load_mpc_config",
]

#: The MPC settings shipped with the project (``configs/mpc.yaml``).
DEFAULT_MPC_CONFIG = os.path.join(str(CONFIG_DIR), "mpc.yaml")


def _positive(default: Any) -> Any:
    return field(default=default, metadata={"gt": 0})


@dataclass(frozen=True)
class SolverSettings:
    """OSQP settings of the MPC solve.

    Attributes
    ----------
    eps_abs, eps_rel : float
        OSQP's absolute and relative tolerances (on the cost scaled to unit mean Hessian
        diagonal).
    max_iter : int
        Iterations before a solve counts as failed (and falls back to LQR).
    rho : float
        OSQP's ADMM step size, fixed: OSQP's adaptation would carry a step size from one
        solve (of any arm) into the next, so that an action would depend on the solves before
        it; on these QPs a fixed 0.1 also needs no more iterations.
    """

    eps_abs: float = _positive(1e-7)
    eps_rel: float = _positive(1e-7)
    max_iter: int = _positive(4000)
    rho: float = _positive(0.1)


@dataclass(frozen=True)
class MPCConfig:
    """One env id's entry of ``configs/mpc.yaml``.

    Attributes
    ----------
    horizon : int
        Prediction horizon ``H`` [control periods].
    linearization_step : float
        Spacing of the grid of operating points [rad].
    target_radius : float
        Within this joint-angle distance of the target [rad] the target's linearisation is used.
    weights, suppress_weights : LQRWeights or None
        Stage weights for ``reach`` (and any task without its own) and ``suppress``; None takes
        the LQR weights of ``configs/lqr.yaml`` for the task.
    solver : SolverSettings
    """

    horizon: int = _positive(20)
    linearization_step: float = _positive(0.1)
    target_radius: float = field(default=0.05, metadata={"ge": 0})
    weights: LQRWeights | None = None
    suppress_weights: LQRWeights | None = None
    solver: SolverSettings = SolverSettings()

    def weights_for(self, task: str | None, controller: ControllerConfig) -> LQRWeights:
        """The stage weights of `task`: this config's, else the LQR weights of `controller`."""
        own = self.suppress_weights if task == "suppress" else None
        own = own or self.weights
        return own if own is not None else controller.weights_for(task)


def load_mpc_config(env_id: str, path: str | os.PathLike[str] | None = None) -> MPCConfig:
    """The MPC settings of ``env_id`` from a YAML file keyed by env id.

    Parameters
    ----------
    env_id : str
    path : str or path-like, optional
        Default :data:`DEFAULT_MPC_CONFIG` (``configs/mpc.yaml``).

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ConfigError
        For invalid YAML, a missing env id or an invalid entry (the message names the key).
    """
    import yaml

    name = os.fspath(path) if path is not None else DEFAULT_MPC_CONFIG
    with open(name, encoding="utf-8") as stream:
        try:
            data = yaml.safe_load(stream)
        except yaml.YAMLError as exc:
            raise ConfigError(f"is not valid YAML: {exc}", subject=name) from None
    if not isinstance(data, Mapping) or env_id not in data:
        known = ", ".join(map(str, data)) if isinstance(data, Mapping) else "none"
        raise ConfigError(f"has no entry for env id {env_id!r} (entries: {known})",
                          subject=name)
    try:
        return dataclass_from_mapping(MPCConfig, data[env_id] or {}, env_id)
    except ConfigError as exc:
        raise exc.from_source(name) from None


def _wrap(angle: np.ndarray) -> np.ndarray:
    return np.remainder(angle + np.pi, 2.0 * np.pi) - np.pi


@dataclass(eq=False)
class _CondensedQP:
    """The horizon about one operating point as a QP in the stacked normalised actions ``a``.

    ``1/2 a^T P a + q^T a`` with ``q = Fe e0 + Fw w - Fr tau*`` equals ``scale / 2 (J(a) -
    J(0))``, with ``J`` the MPC cost from the deviation ``e0`` to the target (rest state ``x*``,
    holding torque ``tau*``) and ``w = (Ad - I)(x* - x_c) - Bd tau_c`` the operating point's
    offset from the target; `solver` solves it under ``-1 <= a <= 1``.
    """

    plant: LQRSolution
    P: np.ndarray
    Fe: np.ndarray
    Fw: np.ndarray
    Fr: np.ndarray
    scale: float
    solver: Any

    def linear_term(self, e0: np.ndarray, target: LQRSolution) -> np.ndarray:
        """``q`` for the deviation `e0` from the rest state of the design `target`."""
        plant = self.plant
        d = target.point.state - plant.point.state
        d[:2] = _wrap(d[:2])
        w = plant.Ad @ d - d - plant.Bd @ plant.point.torque
        return self.Fe @ e0 + self.Fw @ w - self.Fr @ target.point.torque


class MPCLaw:
    """The MPC solve of one controller, shared by :class:`MPCPolicy` and
    :class:`OutputFeedbackMPC`.

    The QP of each operating point uses that point's own design: its plant, its weights
    ``Q``, ``R`` and its Riccati solution as terminal cost (on the deviation from the target).
    So the QP of a grid point serves every target, is built once, and an action far from the
    target costs one OSQP solve; within ``target_radius`` of the target the target's design
    is used, where MPC is LQR with the torque limits.

    Parameters
    ----------
    model : FlexArmModel
    dt : float
        Control period [s].
    torque_limits : array_like (2,)
        [N m] at normalised actions of +-1.
    config : MPCConfig
    design : callable
        ``theta (2,) -> LQRSolution`` (cached by the caller): the plant, weights and Riccati
        solution at rest at joint angles ``theta``; the target's is also the fallback gain.

    Attributes
    ----------
    solves, fallbacks : int
        QPs solved, and those replaced by the saturated LQR action.
    condensations : int
        QPs condensed (grid points, and targets reached).
    action_times : list of float
        Wall time of each :meth:`torque` call [s].
    """

    #: Condensed QPs kept (grid points and targets).
    cache_size = 4096

    def __init__(self, model: Any, dt: float, torque_limits: Any, config: MPCConfig,
                 design: Callable[[np.ndarray], LQRSolution]):
        self.model = model
        self.dt = float(dt)
        self.limits = np.asarray(torque_limits, dtype=float).reshape(2)
        self.config = config
        self.design = design
        self.horizon = int(config.horizon)
        self.step = float(config.linearization_step)
        gravity = np.asarray(model.config.gravity, dtype=float)
        #: The dynamics do not depend on theta1 when gravity lies along the joint axes (z).
        self.theta1_invariant = bool(np.allclose(gravity[:2], 0.0))
        self._qps: OrderedDict[tuple, _CondensedQP] = OrderedDict()
        self._warm: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self.solves = 0
        self.fallbacks = 0
        self.condensations = 0
        self.action_times: list[float] = []
        if self.theta1_invariant:
            n = int(math.ceil(math.pi / self.step))
            for th2 in self.step * np.arange(-n, n + 1):
                self._qp_at(("grid", 0.0, float(th2)))

    # ------------------------------------------------------------------ operating points
    def grid_key(self, theta: np.ndarray) -> tuple[float, float]:
        """The grid operating point nearest joint angles `theta` (theta1 = 0 if invariant)."""
        t = _wrap(np.asarray(theta, dtype=float))
        g = np.round(t / self.step) * self.step
        return (0.0 if self.theta1_invariant else float(g[0]), float(g[1]))

    def qp(self, theta: np.ndarray, target: np.ndarray) -> _CondensedQP:
        """The condensed QP at joint angles `theta` for `target` (cached)."""
        near = np.max(np.abs(_wrap(np.asarray(theta) - target))) <= self.config.target_radius
        point = target if near else self.grid_key(theta)
        return self._qp_at(("target" if near else "grid", *map(float, point)))

    def _qp_at(self, key: tuple) -> _CondensedQP:
        qp = self._qps.get(key)
        if qp is None:
            qp = self._condense(self.design(np.array(key[1:])))
            self.condensations += 1
            self._qps[key] = qp
            if len(self._qps) > self.cache_size:
                self._qps.popitem(last=False)
        else:
            self._qps.move_to_end(key)
        return qp

    # ------------------------------------------------------------------ condensing
    def _condense(self, plant: LQRSolution) -> _CondensedQP:
        import osqp
        import scipy.sparse as sp

        H, nx, m = self.horizon, plant.Ad.shape[0], 2
        Ad, BL = plant.Ad, plant.Bd * self.limits[None, :]
        powers_B = np.empty((H, nx, m))  # Ad^i Bd L
        Phi = np.empty((H, nx, nx))  # Ad^(k+1)
        Psi = np.empty((H, nx, nx))  # sum_{i<=k} Ad^i
        AB, Ak, S = BL.copy(), np.eye(nx), np.zeros((nx, nx))
        for k in range(H):
            powers_B[k] = AB
            AB = Ad @ AB
            S = S + Ak
            Psi[k] = S
            Ak = Ad @ Ak
            Phi[k] = Ak
        lag = np.arange(H)[:, None] - np.arange(H)[None, :]
        Gamma = np.where((lag >= 0)[:, :, None, None], powers_B[np.maximum(lag, 0)], 0.0)
        Gamma = Gamma.transpose(0, 2, 1, 3).reshape(H * nx, H * m)
        Qbar = np.broadcast_to(plant.Q, (H, nx, nx)).copy()
        Qbar[-1] = plant.X
        QG = np.matmul(Qbar, Gamma.reshape(H, nx, H * m)).reshape(H * nx, H * m)
        P = Gamma.T @ QG + np.kron(np.eye(H), self.limits[:, None] * plant.R * self.limits)
        P = 0.5 * (P + P.T)
        scale = 1.0 / float(np.mean(np.diag(P)))
        # tau* enters through R: (L a - tau*)^T R (L a - tau*) -> -2 (L R tau*)^T a.
        Fr = np.tile(self.limits[:, None] * plant.R, (H, 1))
        solver = osqp.OSQP()
        s_cfg = self.config.solver
        solver.setup(sp.csc_matrix(np.triu(scale * P)), np.zeros(H * m),
                     sp.identity(H * m, format="csc"), -np.ones(H * m), np.ones(H * m),
                     verbose=False, warm_starting=True, polishing=False,
                     eps_abs=s_cfg.eps_abs, eps_rel=s_cfg.eps_rel, max_iter=s_cfg.max_iter,
                     adaptive_rho=False, rho=s_cfg.rho)
        return _CondensedQP(plant=plant, P=scale * P,
                            Fe=scale * (QG.T @ Phi.reshape(H * nx, nx)),
                            Fw=scale * (QG.T @ Psi.reshape(H * nx, nx)), Fr=scale * Fr,
                            scale=scale, solver=solver)

    # ------------------------------------------------------------------ the law
    def reset(self, arm: int) -> None:
        """Forget arm `arm`'s warm start (at its episode start)."""
        self._warm.pop(arm, None)

    def torque(self, arm: int, state: np.ndarray, target: np.ndarray) -> np.ndarray:
        """The MPC torque [N m] (2,) of arm `arm` at `state` (nx,) towards `target` (2,);
        within the limits and finite, the saturated LQR torque if the solve fails."""
        start = time.perf_counter()
        target = np.asarray(target, dtype=float)
        lqr = self.design(target)
        e0 = state - lqr.point.state
        e0[:2] = _wrap(e0[:2])
        qp = self.qp(state[:2], target)
        n = qp.P.shape[0]
        x0, y0 = self._warm.get(arm, (np.zeros(n), np.zeros(n)))
        qp.solver.update(q=qp.linear_term(e0, lqr))
        qp.solver.warm_start(x=x0, y=y0)
        result = qp.solver.solve(raise_error=False)  # a failure falls back to LQR below
        self.solves += 1
        a = result.x
        if result.info.status_val != 1 or a is None or not np.all(np.isfinite(a)):
            self.fallbacks += 1
            self._warm.pop(arm, None)
            tau = np.clip(lqr.point.torque - lqr.K @ e0, -self.limits, self.limits)
        else:
            a = np.clip(a, -1.0, 1.0)
            y = np.asarray(result.y)
            self._warm[arm] = (np.concatenate([a[2:], a[-2:]]), np.concatenate([y[2:], y[-2:]]))
            tau = self.limits * a[:2]
        self.action_times.append(time.perf_counter() - start)
        return tau


def _mpc_weights(config: ControllerConfig, mpc: MPCConfig, task: str | None) -> LQRWeights:
    return mpc.weights_for(task, config)


class MPCPolicy(FullStateLQR):
    """Linear MPC with **privileged** access to the full model state (:class:`MPCLaw`).

    Parameters
    ----------
    model, dt, torque_limits, config, state_source, task
        As :class:`agents.lqr.FullStateLQR` (`config` supplies the LQR weights where `mpc`
        has none).
    mpc : MPCConfig, optional
        Horizon, weights and solver settings (default: ``MPCConfig()``).
    """

    def __init__(self, model: Any, dt: float, torque_limits: Any,
                 config: ControllerConfig | None = None,
                 state_source: Callable[[], tuple[np.ndarray, np.ndarray]] | None = None,
                 task: str | None = None, mpc: MPCConfig | None = None):
        super().__init__(model, dt, torque_limits, config, state_source, task)
        self.mpc_config = mpc or MPCConfig()
        self.weights = _mpc_weights(self.config, self.mpc_config, task)
        self.law = MPCLaw(model, dt, self.torque_limits, self.mpc_config, self.solution)

    @classmethod
    def from_env(cls, env: Any, config: ControllerConfig | None = None,
                 mpc: MPCConfig | None = None) -> MPCPolicy:
        """Build one for a FlexArm env (single or natively batched), reading its state."""
        from agents import envutils

        spec = envutils.env_spec(env)
        return cls(spec.model, spec.dt, spec.torque_limits, config,
                   state_source=lambda: envutils.privileged_state(env), task=spec.task,
                   mpc=mpc)

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """SB3-style ``predict``: MPC actions for the env's current (privileged) state; arms
        flagged in `episode_start` (all when it is None) start without a warm start."""
        if self.state_source is None:
            raise RuntimeError("MPCPolicy.predict needs a state_source (use from_env)")
        states, targets = self.state_source()
        batch = states.shape[0]
        starts = (np.ones(batch, dtype=bool) if episode_start is None
                  else np.broadcast_to(np.asarray(episode_start, dtype=bool), (batch,)))
        targets = np.broadcast_to(targets, (batch, 2))
        actions = np.empty((batch, 2), dtype=np.float32)
        for i in range(batch):
            if starts[i]:
                self.law.reset(i)
            target = np.array(self._key(targets[i]))
            actions[i] = self.normalise(self.law.torque(i, states[i].astype(float), target))
        single = np.ndim(observation) == 1
        return (actions[0] if single else actions), state


class OutputFeedbackMPC(OutputFeedbackLQR):
    """:class:`MPCLaw` on the steady-state Kalman estimate of
    :class:`agents.lqr.OutputFeedbackLQR` (which sees only the env's observations).

    Parameters
    ----------
    model, dt, torque_limits, observe, target_from_observation, config, init_iterations,
    task, channels, periods
        As :class:`agents.lqr.OutputFeedbackLQR`.
    mpc : MPCConfig, optional
    """

    def __init__(self, *args: Any, mpc: MPCConfig | None = None, **kwargs: Any):
        super().__init__(*args, **kwargs)
        self.mpc_config = mpc or MPCConfig()
        self.weights = _mpc_weights(self.config, self.mpc_config, self.task)
        self.law = MPCLaw(self.model, self.dt, self.torque_limits, self.mpc_config,
                          self.solution)

    def control_torque(self, arm: int, estimate: np.ndarray, target: np.ndarray,
                       start: bool) -> np.ndarray:
        """The MPC torque [N m] at the state estimate."""
        if start:
            self.law.reset(arm)
        return self.law.torque(arm, estimate, target)
