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
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from agents.controller_config import ControllerConfig, LQRWeights, load_env_entry
from agents.lqr import FullStateLQR, LQRSolution, OutputFeedbackLQR
from flexarm_env.config import CONFIG_DIR

__all__ = [
    "DEFAULT_MPC_CONFIG",
    "MPCConfig",
    "MPCLaw",
    "MPCPolicy",
    "OutputFeedbackMPC",
    "SolverSettings",
    "load_mpc_config",
    "validity_constraints",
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
        OSQP's absolute and relative tolerances of its ADMM iterations (on the cost scaled to
        unit mean Hessian diagonal).
    max_iter : int
        Iterations before a solve counts as failed (and falls back to LQR).
    rho : float
        OSQP's initial ADMM step size.
    adaptive_rho : bool
        OSQP's step-size adaptation, every 25 iterations (a fixed interval, not OSQP's default
        timed one, which would make solves depend on the machine's speed); the step size is
        reset to `rho` after each solve that changed it, so no action depends on earlier
        solves (of this arm or another).
    polish : bool
        OSQP's solution polishing: from the active set the iterations found, one linear
        solve for the exact minimiser of the box- and constraint-bounded QP; where it fails
        the ADMM iterate (at the tolerances) is used.
    """

    eps_abs: float = _positive(1e-4)
    eps_rel: float = _positive(1e-4)
    max_iter: int = _positive(4000)
    rho: float = _positive(0.1)
    adaptive_rho: bool = True
    polish: bool = True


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
    constraint_margin : float or None
        The predicted link rates (``theta1_dot``, ``theta1_dot + theta2_dot``) and in-plane tip
        deflections of both links are kept within this fraction of the env's validity limits
        (``max_link_rate``, ``max_deflection``), softly: one slack variable, the largest
        violation as a fraction of the limits, costs ``constraint_penalty`` (linear and
        quadratic, on the cost scaled to unit mean Hessian diagonal: an exact penalty, so the
        constraints hold wherever they can). None: no state constraints.
    constraint_penalty : float
    output_constraints : bool
        Whether :class:`OutputFeedbackMPC` keeps the state constraints too (on its estimate).
    solver : SolverSettings
    """

    horizon: int = _positive(20)
    linearization_step: float = _positive(0.1)
    target_radius: float = field(default=0.05, metadata={"ge": 0})
    weights: LQRWeights | None = None
    suppress_weights: LQRWeights | None = None
    constraint_margin: float | None = _positive(0.7)
    constraint_penalty: float = _positive(1e4)
    output_constraints: bool = False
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
    FileNotFoundError, ConfigError
        As :func:`agents.controller_config.load_env_entry`.
    """
    return load_env_entry(MPCConfig, env_id, DEFAULT_MPC_CONFIG if path is None else path)


def _wrap(angle: np.ndarray) -> np.ndarray:
    return np.remainder(angle + np.pi, 2.0 * np.pi) - np.pi


def _shift(values: np.ndarray, width: int) -> np.ndarray:
    """A horizon's stacked per-step values moved one step on (the last step repeated)."""
    return np.concatenate([values[width:], values[len(values) - width:]]) if width else values


@dataclass(eq=False)
class _CondensedQP:
    """The horizon about one operating point as a QP in the stacked normalised actions ``a``.

    ``1/2 a^T P a + q^T a`` with ``q = Fe e0 + Fw w - Fr tau*`` equals ``scale / 2 (J(a) -
    J(0))``, with ``J`` the MPC cost from the deviation ``e0`` to the target (rest state ``x*``,
    holding torque ``tau*``) and ``w = (Ad - I)(x* - x_c) - Bd tau_c`` the operating point's
    offset from the target; `solver` solves it under ``-1 <= a <= 1``, with the slack ``s``
    (the QP's last variable) and the constrained quantities of the horizon, as fractions of
    their limits, ``z = Ge a + Ze e0 + Zw w + z*`` within ``+-(margin + s)``.
    """

    plant: LQRSolution
    P: np.ndarray
    Fe: np.ndarray
    Fw: np.ndarray
    Fr: np.ndarray
    Ge: np.ndarray
    Ze: np.ndarray
    Zw: np.ndarray
    scale: float
    solver: Any

    def offset(self, target: LQRSolution) -> np.ndarray:
        """``w`` for the design `target`."""
        plant = self.plant
        d = target.point.state - plant.point.state
        d[:2] = _wrap(d[:2])
        return plant.Ad @ d - d - plant.Bd @ plant.point.torque

    def linear_term(self, e0: np.ndarray, w: np.ndarray, target: LQRSolution) -> np.ndarray:
        """``q`` (of the actions) for the deviation `e0` from the rest state of `target` and
        the offset ``w = offset(target)``."""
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
    constraints : tuple (Cz (p, nx), zmax (p,)) or None
        Quantities ``z = Cz x`` of the state to keep within ``config.constraint_margin *
        zmax`` over the horizon (:meth:`MPCPolicy.from_env` passes the link rates and in-plane
        tip deflections with the env's validity limits); None: none.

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
                 design: Callable[[np.ndarray], LQRSolution],
                 constraints: tuple[np.ndarray, np.ndarray] | None = None):
        self.model = model
        self.dt = float(dt)
        self.limits = np.asarray(torque_limits, dtype=float).reshape(2)
        self.config = config
        self.design = design
        self.horizon = int(config.horizon)
        self.step = float(config.linearization_step)
        nx = 2 * model.layout.nq
        if constraints is None or config.constraint_margin is None:
            self._Cz = np.zeros((0, nx))
        else:
            Cz, zmax = (np.asarray(c, dtype=float) for c in constraints)
            self._Cz = Cz / zmax[:, None]  # as fractions of the limits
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
        Cz = self._Cz
        Ge = np.matmul(Cz, Gamma.reshape(H, nx, H * m)).reshape(-1, H * m)
        Ze = np.matmul(Cz, Phi).reshape(-1, nx)
        Zw = np.matmul(Cz, Psi).reshape(-1, nx)
        # Variables [a (2H), s]; rows: the action box, s >= 0, z - s <= margin, z + s >= -margin.
        n, rows = H * m, Ge.shape[0]
        penalty = self.config.constraint_penalty
        P_ext = np.zeros((n + 1, n + 1))
        P_ext[:n, :n] = scale * P
        P_ext[n, n] = penalty
        A = sp.vstack([sp.identity(n + 1, format="csc"),
                       sp.csc_matrix(np.hstack([Ge, -np.ones((rows, 1))])),
                       sp.csc_matrix(np.hstack([Ge, np.ones((rows, 1))]))], format="csc")
        inf = np.full(rows, np.inf)
        lower = np.concatenate([-np.ones(n), [0.0], -inf, np.zeros(rows)])
        upper = np.concatenate([np.ones(n), [np.inf], np.zeros(rows), inf])
        solver = osqp.OSQP()
        s_cfg = self.config.solver
        solver.setup(sp.csc_matrix(np.triu(P_ext)), np.zeros(n + 1), A, lower, upper,
                     verbose=False, warm_starting=True, polishing=s_cfg.polish,
                     eps_abs=s_cfg.eps_abs, eps_rel=s_cfg.eps_rel, max_iter=s_cfg.max_iter,
                     adaptive_rho=s_cfg.adaptive_rho, adaptive_rho_interval=25, rho=s_cfg.rho)
        return _CondensedQP(plant=plant, P=scale * P,
                            Fe=scale * (QG.T @ Phi.reshape(H * nx, nx)),
                            Fw=scale * (QG.T @ Psi.reshape(H * nx, nx)), Fr=scale * Fr,
                            Ge=Ge, Ze=Ze, Zw=Zw, scale=scale, solver=solver)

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
        n, rows = qp.P.shape[0], qp.Ge.shape[0]
        x0, y0 = self._warm.get(arm, (np.zeros(n + 1), np.zeros(n + 1 + 2 * rows)))
        w = qp.offset(lqr)
        z_free = qp.Ze @ e0 + qp.Zw @ w + np.tile(self._Cz @ lqr.point.state, self.horizon)
        margin = self.config.constraint_margin or 0.0
        inf = np.full(rows, np.inf)
        penalty = self.config.constraint_penalty
        qp.solver.update(
            q=np.concatenate([qp.linear_term(e0, w, lqr), [penalty]]),
            l=np.concatenate([-np.ones(n), [0.0], -inf, -margin - z_free]),
            u=np.concatenate([np.ones(n), [np.inf], margin - z_free, inf]))
        qp.solver.warm_start(x=x0, y=y0)
        result = qp.solver.solve(raise_error=False)  # a failure falls back to LQR below
        if result.info.rho_updates:
            qp.solver.update_settings(rho=self.config.solver.rho)
        self.solves += 1
        a = result.x
        if result.info.status_val != 1 or a is None or not np.all(np.isfinite(a)):
            self.fallbacks += 1
            self._warm.pop(arm, None)
            tau = np.clip(lqr.point.torque - lqr.K @ e0, -self.limits, self.limits)
        else:
            a = np.clip(a[:n], -1.0, 1.0)
            y = np.asarray(result.y)
            p = self._Cz.shape[0]
            self._warm[arm] = (np.concatenate([a[2:], a[-2:], result.x[n:]]), np.concatenate(
                [y[2:n], y[n - 2:n + 1], _shift(y[n + 1: n + 1 + rows], p),
                 _shift(y[n + 1 + rows:], p)]))
            tau = self.limits * a[:2]
        self.action_times.append(time.perf_counter() - start)
        return tau


def validity_constraints(model: Any, max_link_rate: float, max_deflection: Any
                         ) -> tuple[np.ndarray, np.ndarray]:
    """``(Cz (4, nx), zmax (4,))``: the link rates ``theta1_dot``, ``theta1_dot +
    theta2_dot`` and the in-plane tip deflections of both links as linear maps of the state,
    with the env's validity limits on them (`max_deflection` (2,) [m] a link)."""
    from flexarm_env.dynamics.kinematics import tip_deflections

    nq = model.layout.nq
    Cz = np.zeros((4, 2 * nq))
    Cz[0, nq] = 1.0
    Cz[1, nq: nq + 2] = 1.0
    Cz[2:, :nq] = np.array(tip_deflections(model, np.eye(nq)).inplane)
    limits = np.concatenate([[max_link_rate] * 2, np.asarray(max_deflection, dtype=float)])
    return Cz, limits


def _constraints_of(spec: Any) -> tuple[np.ndarray, np.ndarray]:
    return validity_constraints(spec.model, spec.max_link_rate, spec.max_deflection)


class MPCPolicy(FullStateLQR):
    """Linear MPC with **privileged** access to the full model state (:class:`MPCLaw`).

    Parameters
    ----------
    model, dt, torque_limits, config, state_source, task
        As :class:`agents.lqr.FullStateLQR` (`config` supplies the LQR weights where `mpc`
        has none).
    mpc : MPCConfig, optional
        Horizon, weights and solver settings (default: ``MPCConfig()``).
    constraints : tuple (Cz, zmax), optional
        State constraints of :class:`MPCLaw` (:meth:`from_env` passes
        :func:`validity_constraints` with the env's limits).
    """

    def __init__(self, model: Any, dt: float, torque_limits: Any,
                 config: ControllerConfig | None = None,
                 state_source: Callable[[], tuple[np.ndarray, np.ndarray]] | None = None,
                 task: str | None = None, mpc: MPCConfig | None = None,
                 constraints: tuple[np.ndarray, np.ndarray] | None = None):
        super().__init__(model, dt, torque_limits, config, state_source, task)
        self.mpc_config = mpc or MPCConfig()
        self.weights = self.mpc_config.weights_for(task, self.config)
        self.law = MPCLaw(model, dt, self.torque_limits, self.mpc_config, self.solution,
                          constraints)

    @classmethod
    def from_env(cls, env: Any, config: ControllerConfig | None = None,
                 mpc: MPCConfig | None = None) -> MPCPolicy:
        """Build one for a FlexArm env (single or natively batched), reading its state."""
        from agents import envutils

        spec = envutils.env_spec(env)
        return cls(spec.model, spec.dt, spec.torque_limits, config,
                   state_source=lambda: envutils.privileged_state(env), task=spec.task,
                   mpc=mpc, constraints=_constraints_of(spec))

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
    constraints : tuple (Cz, zmax), optional
        As :class:`MPCPolicy`.
    """

    def __init__(self, *args: Any, mpc: MPCConfig | None = None,
                 constraints: tuple[np.ndarray, np.ndarray] | None = None, **kwargs: Any):
        super().__init__(*args, **kwargs)
        self.mpc_config = mpc or MPCConfig()
        self.weights = self.mpc_config.weights_for(self.task, self.config)
        self.law = MPCLaw(self.model, self.dt, self.torque_limits, self.mpc_config,
                          self.solution, constraints)

    @classmethod
    def from_env(cls, env: Any, config: ControllerConfig | None = None,
                 **kwargs: Any) -> OutputFeedbackMPC:
        """Build one for a FlexArm env (as :meth:`OutputFeedbackLQR.from_env`), with the
        env's validity limits as state constraints where ``mpc.output_constraints``."""
        from agents import envutils

        mpc = kwargs.get("mpc") or MPCConfig()
        if mpc.output_constraints:
            kwargs.setdefault("constraints", _constraints_of(envutils.env_spec(env)))
        return super().from_env(env, config, **kwargs)

    def control_torque(self, arm: int, estimate: np.ndarray, target: np.ndarray,
                       start: bool) -> np.ndarray:
        """The MPC torque [N m] at the state estimate."""
        if start:
            self.law.reset(arm)
        return self.law.torque(arm, estimate, target)
