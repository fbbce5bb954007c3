"""The best vibration suppression any torque-limited controller can reach: a constrained bound.

On ``suppress`` the arm starts at rest at joint angles ``theta`` with a known elastic state and
the torque is held over each control period. On the zero-order-hold linearisation about that
rest state (:func:`agents.plant.discrete_plant`, the one :func:`agents.lqr.design_lqr` uses),
the four tip deflections minus their quasi-static values -- the quantity behind
:mod:`agents.evaluate`'s ``rms_tip_deflection`` -- are an affine function of the whole torque
sequence,

``y[k+1] = Cm Ad^(k+1) dx0 + sum_{j<=k} Cm Ad^(k-j) Bd dtau[j]``,  ``k = 0 .. H-1``,

so minimising ``sum_k |y[k+1]|^2`` over every torque sequence within the torque limits is a
bounded linear least-squares problem (:func:`scipy.optimize.lsq_linear`, method ``bvls``, which
solves it exactly). The system is deterministic, so a plan made from the initial state is as
good as any feedback: no policy -- feedback, learned or planned -- gives a smaller RMS of this
episode on the linearised model, and the ratio of the zero-torque RMS deflection to the
optimum's bounds the reduction any controller within the torque limits achieves (up to the
linearisation error). The bound is also reached: :class:`OptimalSuppressionPolicy` runs the
optimal torques on the nonlinear env (``python -m agents.evaluate --policy optimal --task
suppress``), which measures that error.

Only the public model API is used: :meth:`FlexArmModel.linearize` through
:func:`agents.plant.discrete_plant`, :meth:`FlexArmModel.static_equilibrium` and
:func:`agents.plant.output_matrices`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import lsq_linear

from agents.plant import DiscretePlant, discrete_plant, output_matrices

__all__ = ["OptimalSuppression", "OptimalSuppressionPolicy",
           "deflection_metric_map", "optimal_suppression", "prediction_matrices"]


def deflection_metric_map(model: Any, theta: Any, step: float = 1e-6) -> np.ndarray:
    """``Cm (4, nx)``: the linear map from a state deviation about the rest state at `theta`
    to the four tip deflections (in-plane link 1, 2, out-of-plane link 1, 2) minus their
    quasi-static values at the *current* joint angles.

    The quasi-static shape moves with the joints, so ``Cm = [C - dS/dtheta, C]`` on the
    coordinates (``dS/dtheta`` by central differences of
    :meth:`FlexArmModel.static_equilibrium`) and the rates.
    """
    th = np.asarray(theta, dtype=float).reshape(2)
    nq = model.layout.nq
    q_star = model.static_equilibrium(th)
    maps = output_matrices(model, q_star)
    C = np.vstack([maps["inplane"], maps["outplane"]])  # (4, nx), coordinates block only
    plus = model.static_equilibrium(th[None] + step * np.eye(2))
    minus = model.static_equilibrium(th[None] - step * np.eye(2))
    dq_static = (plus - minus).T / (2.0 * step)  # (nq, 2)
    Cm = C.copy()
    Cm[:, :2] -= C[:, :nq] @ dq_static
    return Cm


def prediction_matrices(Ad: np.ndarray, Bd: np.ndarray, C: np.ndarray, horizon: int
                        ) -> tuple[np.ndarray, np.ndarray]:
    """``F (H, p, nx)`` and ``G (H p, H m)`` with ``y[k+1] = F[k] dx0 + (G u)[k]`` for
    ``dx[k+1] = Ad dx[k] + Bd u[k]``, ``y = C dx`` and ``u`` stacked step by step."""
    if horizon < 1:
        raise ValueError(f"horizon must be at least 1 step, got {horizon}")
    nx = Ad.shape[0]
    p, m = C.shape[0], Bd.shape[1]
    F = np.empty((horizon, p, nx))
    CA = C.copy()  # C Ad^k
    markov = np.empty((horizon, p, m))  # C Ad^k Bd
    for k in range(horizon):
        markov[k] = CA @ Bd
        CA = CA @ Ad
        F[k] = CA
    lag = np.arange(horizon)[:, None] - np.arange(horizon)[None, :]
    G = np.where((lag >= 0)[:, :, None, None], markov[np.maximum(lag, 0)], 0.0)
    return F, G.transpose(0, 2, 1, 3).reshape(horizon * p, horizon * m)


@dataclass(frozen=True, eq=False)
class OptimalSuppression:
    """The torque-limited optimum of one episode (see :func:`optimal_suppression`).

    Attributes
    ----------
    actions : ndarray (H, 2)
        Normalised env actions (torque / torque limit), within [-1, 1].
    deflection : ndarray (H, 4)
        Predicted metric deflections [m] after each step under `actions`.
    free_deflection : ndarray (H, 4)
        The same under zero torque.
    status : int
        :func:`scipy.optimize.lsq_linear`'s status (1 or 3: converged).
    """

    actions: np.ndarray
    deflection: np.ndarray
    free_deflection: np.ndarray
    status: int

    @property
    def mean_square(self) -> float:
        """Mean over the steps of ``|y|^2`` under the optimal torques [m^2]."""
        return float(np.mean(np.sum(self.deflection**2, axis=1)))

    @property
    def free_mean_square(self) -> float:
        """Mean over the steps of ``|y|^2`` under zero torque [m^2]."""
        return float(np.mean(np.sum(self.free_deflection**2, axis=1)))

    @property
    def ratio(self) -> float:
        """Zero-torque RMS over optimal RMS: on the linearised model no controller reduces
        this episode's more."""
        return math.sqrt(self.free_mean_square / self.mean_square)


def optimal_suppression(model: Any, plant: DiscretePlant, state: Any, torque_limits: Any,
                        horizon: int) -> OptimalSuppression:
    """Torques within the limits that minimise the linearised RMS tip deflection over
    `horizon` steps from `state`, on `plant` (an :class:`agents.lqr.LQRSolution` is one).

    Zero torque is the free arm (the joints unactuated), as in the env: the deviation from the
    holding torque ``tau*`` is ``tau - tau*`` with ``|tau| <= torque_limits``.
    """
    limits = np.asarray(torque_limits, dtype=float).reshape(2)
    point = plant.point
    dx0 = np.asarray(state, dtype=float) - point.state
    dx0[:2] = np.remainder(dx0[:2] + np.pi, 2.0 * np.pi) - np.pi
    Cm = deflection_metric_map(model, point.theta)
    F, G = prediction_matrices(plant.Ad, plant.Bd, Cm, horizon)
    # Variables: actions a (normalised); dtau = limits * a - tau*.
    hold = point.torque / limits
    Ga = G * np.tile(limits, horizon)[None, :]
    # y = Ga a + free, with free the zero-torque (a = 0) response.
    free = np.einsum("kpx,x->kp", F, dx0).reshape(-1) - Ga @ np.tile(hold, horizon)
    # Scale to mm so the solver's tolerances see order-one numbers.
    sol = lsq_linear(1e3 * Ga, -1e3 * free, bounds=(-1.0, 1.0), method="bvls", tol=1e-12)
    actions = sol.x.reshape(horizon, 2)
    y = (Ga @ sol.x + free).reshape(horizon, -1)
    return OptimalSuppression(actions=actions, deflection=y,
                              free_deflection=free.reshape(horizon, -1),
                              status=int(sol.status))


class OptimalSuppressionPolicy:
    """The torque-limited optimum as a ``predict`` policy: optimal open-loop control.

    **Privileged**: at each arm's episode start it reads the full model state and plans the
    whole episode's torques (:func:`optimal_suppression`, `horizon` steps, on the
    linearisation about the arm's starting joint angles), then replays them open loop; it
    also knows the episode length. It is only meaningful on ``suppress``, where the arm starts
    at rest and the linearisation holds; nothing reduces the linearised RMS tip deflection
    more. Open loop, it does not correct the linearisation error (feedback would).

    Parameters
    ----------
    model, dt, torque_limits
        As :class:`agents.lqr.FullStateLQR`.
    horizon : int
        Steps planned (the env's episode length).
    state_source : callable
        ``() -> (states (B, nx), target_theta (B, 2))`` (:meth:`from_env` provides one).
    """

    def __init__(self, model: Any, dt: float, torque_limits: Any, horizon: int,
                 state_source: Any):
        self.model = model
        self.dt = float(dt)
        self.torque_limits = np.asarray(torque_limits, dtype=float).reshape(2)
        self.horizon = int(horizon)
        self.state_source = state_source
        self._plans: list[np.ndarray] = []
        self._steps = np.zeros(0, dtype=int)

    @classmethod
    def from_env(cls, env: Any) -> OptimalSuppressionPolicy:
        """Build one for a FlexArm env on ``suppress`` (raises ValueError on another task)."""
        from agents import envutils

        spec = envutils.env_spec(env)
        if spec.task != "suppress":
            raise ValueError(f"the optimal-suppression bound is defined on task 'suppress' "
                             f"only (the arm starts at rest, so the linearisation holds); "
                             f"this env's task is {spec.task!r}")
        return cls(spec.model, spec.dt, spec.torque_limits, spec.max_episode_steps,
                   state_source=lambda: envutils.privileged_state(env))

    def plan(self, state: Any) -> OptimalSuppression:
        """The optimum of one arm from `state` (nx,), linearised at rest at its joint angles."""
        x = np.asarray(state, dtype=float)
        plant = discrete_plant(self.model, x[:2], self.dt)
        return optimal_suppression(self.model, plant, state, self.torque_limits, self.horizon)

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """Actions of the plans; arms flagged in `episode_start` (all on the first call) are
        planned anew from their current state."""
        states, _ = self.state_source()
        batch = states.shape[0]
        if len(self._plans) != batch:
            self._plans = [np.zeros((1, 2))] * batch
            self._steps = np.zeros(batch, dtype=int)
            episode_start = np.ones(batch, dtype=bool)
        starts = (np.zeros(batch, dtype=bool) if episode_start is None
                  else np.broadcast_to(np.asarray(episode_start, dtype=bool), (batch,)))
        actions = np.empty((batch, 2), dtype=np.float32)
        for i in range(batch):
            if starts[i]:
                self._plans[i] = self.plan(states[i]).actions
                self._steps[i] = 0
            plan = self._plans[i]
            actions[i] = plan[min(self._steps[i], plan.shape[0] - 1)]
            self._steps[i] += 1
        single = np.ndim(observation) == 1
        return (actions[0] if single else actions), state
