"""Linear-quadratic baselines for the flexible arm: LQR on the linearised coupled model.

The design follows :func:`control.dlqr` of python-control:

1. **Plant.** :func:`agents.plant.discrete_plant`: the arm at rest at the target joint angles
   ``theta*`` under gravity (state ``x*``, holding torque ``tau*``), linearised there and
   discretised by zero-order hold at the env's control period.
2. **Weights.** ``Q`` and ``R`` have physical meaning
   (:class:`~agents.controller_config.LQRWeights`, Bryson's rule: the inverse square of the
   largest acceptable tip error, deflection, twist, rate and torque, mapped to the state by
   :func:`agents.plant.output_matrices`; :func:`weight_matrices`). They come from
   ``configs/lqr.yaml`` keyed by env id (:mod:`agents.controller_config`).
3. **Riccati.** :func:`design_lqr` scales states by their Bryson bounds and torques by their
   limits and solves the discrete algebraic Riccati equation with :func:`agents.linalg.dlqr`:
   :func:`scipy.linalg.solve_discrete_are`, retried without balancing and then by the
   structure-preserving doubling algorithm where scipy fails (on some ``suppress`` designs),
   each solution checked for its residual and a stable closed loop.

Two policies expose SB3's ``predict(obs, state=None, episode_start=None, deterministic=True)``:

* :class:`FullStateLQR` -- **privileged**: it reads the full model state (generalised
  coordinates and rates, which no sensor gives) from the environment, not from the
  observation. An upper bound for what linear feedback can do, not a deployable controller.
* :class:`OutputFeedbackLQR` -- the same gain on the estimate of a steady-state Kalman filter
  that sees only the env's observations (:func:`agents.linalg.dlqe` gives its gain).

Both map the torque ``tau = tau* - K (x - x*)`` to the env's normalised actions
``tau / torque_limits`` and saturate them at ``[-1, 1]`` (the torque limits). Designs are
cached per target (``reach`` draws a new target every episode).
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from agents.controller_config import ControllerConfig, LQRWeights
from agents.linalg import dlqe, dlqr
from agents.plant import DiscretePlant, discrete_plant, observation_jacobian, output_matrices
from flexarm_env.envs.physics import wrap_angle

__all__ = [
    "FILTERED_OBSERVATIONS",
    "FullStateLQR",
    "KalmanSolution",
    "LQRSolution",
    "OutputFeedbackLQR",
    "design_lqr",
    "weight_matrices",
]


# --------------------------------------------------------------------------------------------
# Design
# --------------------------------------------------------------------------------------------


def weight_matrices(model: Any, q: np.ndarray, weights: LQRWeights,
                    torque_limits: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``Q (nx, nx)`` and ``R (2, 2)`` of :class:`~agents.controller_config.LQRWeights` at
    coordinates ``q``."""
    maps = output_matrices(model, q)
    nx = 2 * model.layout.nq
    Q = np.zeros((nx, nx))
    for key, C in maps.items():
        bound = getattr(weights, key)
        if bound is not None:
            Q += C.T @ C / bound**2
    R = np.diag(1.0 / (weights.torque * np.asarray(torque_limits, dtype=float)) ** 2)
    return Q, R


@dataclass(frozen=True, eq=False)
class LQRSolution(DiscretePlant):
    """An LQR design about one operating point (see :func:`design_lqr`): the
    :class:`~agents.plant.DiscretePlant` it was designed on (``point``, ``A``, ``B``, ``Ad``,
    ``Bd``, ``dt``) and the design.

    The control law is ``tau = torque - K (x - state)``, theta errors wrapped to ``[-pi, pi)``.

    Attributes
    ----------
    Q, R : ndarray
        The weights.
    K : ndarray (2, nx)
        Gain in N m per state unit.
    X : ndarray (nx, nx)
        Riccati solution.
    eigenvalues : ndarray (nx,)
        Closed-loop discrete eigenvalues ``eig(Ad - Bd K)``.
    """

    Q: np.ndarray
    R: np.ndarray
    K: np.ndarray
    X: np.ndarray
    eigenvalues: np.ndarray

    @property
    def spectral_radius(self) -> float:
        """``max |eig(Ad - Bd K)|``; below one for a stabilising design."""
        return float(np.max(np.abs(self.eigenvalues)))


def design_lqr(model: Any, theta: Any, dt: float, torque_limits: Any,
               weights: LQRWeights | None = None) -> LQRSolution:
    """LQR about the arm at rest at ``theta``, discretised by zero-order hold at ``dt``.

    Minimises ``sum_k dx[k]^T Q dx[k] + dtau[k]^T R dtau[k]`` with ``dx = x - x*`` and
    ``dtau = tau - tau*`` on ``dx[k+1] = Ad dx[k] + Bd dtau[k]`` (:func:`~agents.linalg.zoh` of
    :meth:`FlexArmModel.linearize` at ``(x*, tau*)``), ``Q`` and ``R`` from `weights`
    (:func:`weight_matrices`).

    Parameters
    ----------
    model : FlexArmModel
    theta : array_like (2,)
        Target joint angles [rad].
    dt : float
        Control period [s] (the env's ``control_period``).
    torque_limits : array_like (2,)
        [N m]; scale ``R``.
    weights : LQRWeights, optional

    Returns
    -------
    LQRSolution
    """
    weights = weights or LQRWeights()
    limits = np.asarray(torque_limits, dtype=float).reshape(2)
    plant = discrete_plant(model, theta, dt)
    point, A, B, Ad, Bd = plant.point, plant.A, plant.B, plant.Ad, plant.Bd
    Q, R = weight_matrices(model, point.state[: model.layout.nq], weights, limits)
    # The Riccati problem in scaled variables (states by their Bryson bounds, torques by their
    # limits) is far better conditioned: the raw Q spans ten decades across coordinates.
    d = np.diag(Q)
    s = 1.0 / np.sqrt(np.maximum(d, 1e-12 * np.max(d)))
    Ks, Xs, E = dlqr(Ad * (s[None, :] / s[:, None]), Bd * (limits[None, :] / s[:, None]),
                     Q * np.outer(s, s), R * np.outer(limits, limits))
    K = Ks * (limits[:, None] / s[None, :])
    X = Xs / np.outer(s, s)
    return LQRSolution(point=point, A=A, B=B, Ad=Ad, Bd=Bd, Q=Q, R=R, K=K, X=X,
                       eigenvalues=E, dt=float(dt))


@dataclass(frozen=True, eq=False)
class KalmanSolution:
    """The steady-state filter of :class:`OutputFeedbackLQR` about one operating point.

    Attributes
    ----------
    C : ndarray (p, nx)
        Jacobian of the filtered observation entries at the operating point.
    L : ndarray (nx, p)
        Filter gain (current-estimate form, :func:`~agents.linalg.dlqe`).
    P : ndarray (nx, nx)
        Prior error covariance.
    eigenvalues : ndarray (nx,)
        Of the estimation error dynamics ``(I - L C) Ad``.
    controller_eigenvalues : ndarray (2 nx,)
        Of the whole linear loop (plant, filter and gain); by the separation principle the
        union of the LQR and filter eigenvalues.
    """

    C: np.ndarray
    L: np.ndarray
    P: np.ndarray
    eigenvalues: np.ndarray
    controller_eigenvalues: np.ndarray

    @property
    def spectral_radius(self) -> float:
        return float(np.max(np.abs(self.controller_eigenvalues)))


# --------------------------------------------------------------------------------------------
# Policies
# --------------------------------------------------------------------------------------------


class _LQRBase:
    """Shared design cache and control law of the LQR policies."""

    #: Designs kept per policy (one per distinct target).
    cache_size = 4096

    def __init__(self, model: Any, dt: float, torque_limits: Any,
                 config: ControllerConfig | None = None, task: str | None = None):
        self.model = model
        self.dt = float(dt)
        self.torque_limits = np.asarray(torque_limits, dtype=float).reshape(2)
        self.config = config or ControllerConfig()
        self.task = task
        self.weights = self.config.weights_for(task)
        self.nq = model.layout.nq
        self.nx = 2 * self.nq
        self._designs: OrderedDict[tuple[float, float], Any] = OrderedDict()

    @staticmethod
    def _key(theta: np.ndarray) -> tuple[float, float]:
        t = wrap_angle(np.asarray(theta, dtype=float))
        return (round(float(t[0]), 12), round(float(t[1]), 12))

    def _cached(self, theta: np.ndarray, build: Callable[[np.ndarray], Any]) -> Any:
        key = self._key(theta)
        design = self._designs.get(key)
        if design is None:
            design = build(np.array(key))
            self._designs[key] = design
            if len(self._designs) > self.cache_size:
                self._designs.popitem(last=False)
        else:
            self._designs.move_to_end(key)
        return design

    def solution(self, theta: Any) -> LQRSolution:
        """The LQR design about target joint angles ``theta`` (2,) (cached)."""
        return self._cached(theta, self._build_lqr)

    def _build_lqr(self, theta: np.ndarray) -> LQRSolution:
        return design_lqr(self.model, theta, self.dt, self.torque_limits, self.weights)

    def _deviation(self, states: np.ndarray, sol: LQRSolution) -> np.ndarray:
        dx = states - sol.point.state
        dx[..., :2] = wrap_angle(dx[..., :2])
        return dx

    def torques(self, states: Any, target_theta: Any) -> np.ndarray:
        """Unsaturated LQR torques ``tau* - K (x - x*)`` [N m], ``(B, 2)``."""
        x = np.atleast_2d(np.asarray(states, dtype=float))
        th = np.broadcast_to(np.asarray(target_theta, dtype=float), (x.shape[0], 2))
        out = np.empty((x.shape[0], 2))
        for i in range(x.shape[0]):
            sol = self.solution(th[i])
            out[i] = sol.point.torque - sol.K @ self._deviation(x[i], sol)
        return out

    def normalise(self, torques: np.ndarray) -> np.ndarray:
        """Torques [N m] to env actions: ``tau / torque_limits`` saturated at [-1, 1]."""
        return np.clip(np.asarray(torques) / self.torque_limits, -1.0, 1.0).astype(np.float32)


class FullStateLQR(_LQRBase):
    """LQR with **privileged** access to the full model state.

    The gain acts on the exact generalised coordinates and rates ``x = [q, qd]`` (modal
    amplitudes included), which the policy reads from the environment through `state_source`
    at every :meth:`predict`, not from the observation. It is the best a linear state feedback
    designed on this model can do and an upper bound for :class:`OutputFeedbackLQR`; it is not
    a controller one could build from the env's sensors.

    Parameters
    ----------
    model : FlexArmModel
        ``env.unwrapped.model``.
    dt : float
        The env's control period [s].
    torque_limits : array_like (2,)
        [N m] that actions of +-1 map to.
    config : ControllerConfig, optional
        Weights (``configs/lqr.yaml``).
    state_source : callable, optional
        ``() -> (states (B, nx), target_theta (B, 2))``, the privileged read used by
        :meth:`predict`. :meth:`from_env` provides one.
    task : str, optional
        Selects the weights (:meth:`~agents.controller_config.ControllerConfig.weights_for`);
        :meth:`from_env` passes the env's task.

    Notes
    -----
    Control law, with ``x*``, ``tau*`` the target's rest state and holding torque
    (:func:`~agents.plant.operating_point`) and ``K`` from :func:`design_lqr`:
    ``a = clip((tau* - K (x - x*)) / tau_max, -1, 1)``. The design is repeated for each new
    target and cached.
    """

    def __init__(self, model: Any, dt: float, torque_limits: Any,
                 config: ControllerConfig | None = None,
                 state_source: Callable[[], tuple[np.ndarray, np.ndarray]] | None = None,
                 task: str | None = None):
        super().__init__(model, dt, torque_limits, config, task)
        self.state_source = state_source

    @classmethod
    def from_env(cls, env: Any, config: ControllerConfig | None = None) -> FullStateLQR:
        """Build one for a FlexArm env (single, wrapped or natively batched), reading its state.

        The model, control period, torque limits and task come from
        :func:`agents.envutils.env_spec`; every :meth:`predict` reads the model states and
        target joint angles through :func:`agents.envutils.privileged_state` (the env's
        ``get_state()`` and ``target``).
        """
        from agents import envutils

        spec = envutils.env_spec(env)
        return cls(spec.model, spec.dt, spec.torque_limits, config,
                   state_source=lambda: envutils.privileged_state(env), task=spec.task)

    def act(self, states: Any, target_theta: Any) -> np.ndarray:
        """Saturated normalised actions ``(B, 2)`` (float32) for states ``(B, nx)``."""
        return self.normalise(self.torques(states, target_theta))

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """SB3-style ``predict``: actions for the env's current (privileged) state.

        `observation` fixes only the output shape (batched or not); the state comes from
        `state_source`. Returns ``(actions, state)`` with `state` passed through.
        """
        if self.state_source is None:
            raise RuntimeError("FullStateLQR.predict needs a state_source (use from_env); "
                               "call act(states, target_theta) directly otherwise")
        states, targets = self.state_source()
        actions = self.act(states, targets)
        single = np.ndim(observation) == 1
        return (actions[0] if single else actions), state


#: Observation entries the filter of :class:`OutputFeedbackLQR` (built by ``from_env``) uses:
#: those whose Jacobian is the same at every arm configuration (joint-angle errors to the
#: target, joint rates, tip deflections, twists and their rates, all in the links' frames).
#: The others (``cos``/``sin`` of the angles, the world-frame tip offsets and target error,
#: the OB error) turn with the arm, so a constant gain designed with their Jacobian at the
#: target would read them with the wrong sign on large moves (docs/results.md).
FILTERED_OBSERVATIONS = (
    "theta1_error", "theta2_error", "theta1_dot", "theta2_dot",
    "inplane_1", "inplane_2", "outplane_1", "outplane_2", "twist_1", "twist_2",
    "inplane_1_rate", "inplane_2_rate", "outplane_1_rate", "outplane_2_rate",
    "twist_1_rate", "twist_2_rate",
)


class OutputFeedbackLQR(_LQRBase):
    """The LQR gain on a steady-state Kalman filter's estimate from the env's observations.

    Sees only what the agent sees: the (scaled) observation vector, of which the filter uses
    the entries `channels` (:data:`FILTERED_OBSERVATIONS` from :meth:`from_env`). The filter
    runs on the discretised linear model about the target (``Ad``, ``Bd``, the same as the
    LQR's) with the constant gain ``L`` of :func:`~agents.linalg.dlqe`; the innovation uses the
    env's own (nonlinear) observation function at the prior estimate, ``y - h(x^-)``, with the
    joint-angle errors wrapped (`periods`):

    .. math::

        x^-[k] = x^* + A_d (\\hat x[k-1] - x^*) + B_d (\\tau[k-1] - \\tau^*), \\quad
        \\hat x[k] = x^-[k] + L (y[k] - h(x^-[k])), \\quad
        \\tau[k] = \\mathrm{sat}(\\tau^* - K (\\hat x[k] - x^*)).

    Noise covariances (:class:`~agents.controller_config.KalmanNoise`, ``configs/lqr.yaml``):
    process ``W = Bd diag((sigma_tau tau_max)^2) Bd^T + sigma_x^2 I`` (an unmodelled torque
    disturbance and a small white state disturbance), measurement ``V = sigma_y^2 I`` in
    observation units.
    The env's observations are noise-free, so these set the filter bandwidth; they are not
    sensor specifications. ``configs/lqr.yaml`` gives each task its own (``suppress_kalman``).

    The target is read from the observation itself (the env observes the joint-angle errors
    to the target). At the start of an episode (`episode_start`, or `state` None) the estimate
    is the least-squares fit of the first observation, ``min |y - h(x)|`` by
    ``init_iterations`` Gauss-Newton steps from the target's rest state (the arm starts at
    rest; the second bending modes, which one observation does not resolve, start at rest).

    Parameters
    ----------
    model, dt, torque_limits, config
        As :class:`FullStateLQR`.
    observe : callable
        ``(states (B, nx), target_theta (B, 2)) -> observations (B, p)``, the env's observation
        function.
    target_from_observation : callable
        ``observations (B, p) -> target_theta (B, 2)``.
    init_iterations : int
        Gauss-Newton iterations of the initial estimate.
    task : str, optional
        As :class:`FullStateLQR`; also selects the noise model
        (:meth:`~agents.controller_config.ControllerConfig.kalman_for`).
    channels : sequence of int, optional
        Indices of the observation entries the filter uses (default all).
    periods : mapping int -> float, optional
        Period (in observation units) of each periodic entry, whose innovation is wrapped.

    Notes
    -----
    :meth:`predict` returns the filter memory as the recurrent ``state`` (as SB3's recurrent
    policies do): an array ``(B, nx + 4)`` holding the estimate, the last torque and the
    episode's target. Pass it
    back on the next call with ``episode_start`` marking new episodes.
    """

    def __init__(self, model: Any, dt: float, torque_limits: Any,
                 observe: Callable[[np.ndarray, np.ndarray], np.ndarray],
                 target_from_observation: Callable[[np.ndarray], np.ndarray],
                 config: ControllerConfig | None = None, init_iterations: int = 5,
                 task: str | None = None, channels: Any = None,
                 periods: Mapping[int, float] | None = None):
        super().__init__(model, dt, torque_limits, config, task)
        self.observe = observe
        self.target_from_observation = target_from_observation
        self.init_iterations = int(init_iterations)
        if channels is None:
            p = np.asarray(observe(np.zeros((1, self.nx)), np.zeros((1, 2)))).shape[-1]
            channels = range(p)
        self.channels = np.array(list(channels), dtype=int)
        periods = dict(periods or {})
        self._periods = np.array([float(periods.get(int(c), 0.0)) for c in self.channels])
        self._filters: OrderedDict[tuple[float, float], KalmanSolution] = OrderedDict()

    @classmethod
    def from_env(cls, env: Any, config: ControllerConfig | None = None,
                 **kwargs: Any) -> OutputFeedbackLQR:
        """Build one for a FlexArm env (single or batched) from its public observation API."""
        from agents import envutils

        spec = envutils.env_spec(env)
        kwargs.setdefault("task", spec.task)
        labels = envutils.observation_labels()
        kwargs.setdefault("channels", [labels.index(name) for name in FILTERED_OBSERVATIONS])
        kwargs.setdefault("periods", {
            labels.index(name): 2.0 * np.pi / float(spec.observation_scale[labels.index(name)])
            for name in ("theta1_error", "theta2_error")})
        return cls(spec.model, spec.dt, spec.torque_limits, spec.observe,
                   spec.target_from_observation, config, **kwargs)

    def kalman(self, theta: Any) -> KalmanSolution:
        """The filter about target ``theta`` (cached)."""
        key = self._key(theta)
        sol = self._filters.get(key)
        if sol is None:
            sol = self._build_kalman(np.array(key))
            self._filters[key] = sol
            if len(self._filters) > self.cache_size:
                self._filters.popitem(last=False)
        return sol

    def _build_kalman(self, theta: np.ndarray) -> KalmanSolution:
        lqr = self.solution(theta)
        noise = self.config.kalman_for(self.task)
        C = observation_jacobian(self.observe, lqr.point.state, theta)[self.channels]
        Bd = lqr.Bd
        W = (Bd @ np.diag((noise.torque * self.torque_limits) ** 2) @ Bd.T
             + noise.state**2 * np.eye(self.nx))
        V = noise.observation**2 * np.eye(C.shape[0])
        L, P, E = dlqe(lqr.Ad, np.eye(self.nx), C, W, V)
        # The whole loop on the linear model, state [x, x_hat_prior] (deviation coordinates):
        # x+ = Ad x - Bd K xh, xh = xp + L C (x - xp), xp+ = Ad xh - Bd K xh.
        n = self.nx
        I = np.eye(n)
        F = lqr.Ad - Bd @ lqr.K
        big = np.block([[lqr.Ad - Bd @ lqr.K @ L @ C, -Bd @ lqr.K @ (I - L @ C)],
                        [F @ L @ C, F @ (I - L @ C)]])
        return KalmanSolution(C=C, L=L, P=P, eigenvalues=E,
                              controller_eigenvalues=np.linalg.eigvals(big))

    def _initial_estimate(self, x_star: np.ndarray, y: np.ndarray, theta: np.ndarray,
                          kf: KalmanSolution) -> np.ndarray:
        """Gauss-Newton least squares ``min |y - h(x)|`` from the target's rest state, with the
        minimum-norm step (directions the observation does not see stay at ``x*``)."""
        est = x_star.copy()
        for _ in range(max(1, self.init_iterations)):
            est = est + np.linalg.lstsq(kf.C, self._innovation(y, est, theta), rcond=1e-9)[0]
        return est

    def _innovation(self, y: np.ndarray, x: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """``y - h(x)`` on the filtered entries, periodic ones wrapped to half a period."""
        r = (y - np.asarray(self.observe(x[None], theta[None]), dtype=float)[0])[self.channels]
        p = self._periods
        wrapped = p > 0
        r[wrapped] = np.remainder(r[wrapped] + 0.5 * p[wrapped], p[wrapped]) - 0.5 * p[wrapped]
        return r

    def _update(self, prior: np.ndarray, y: np.ndarray, theta: np.ndarray,
                kf: KalmanSolution) -> np.ndarray:
        return prior + kf.L @ self._innovation(y, prior, theta)

    def control_torque(self, arm: int, estimate: np.ndarray, target: np.ndarray,
                       start: bool) -> np.ndarray:
        """The control law on the state estimate: the saturated LQR torque [N m] (2,).

        `arm` is the env index in the batch and `start` flags its episode start; subclasses
        with memory of their own (:class:`agents.mpc.OutputFeedbackMPC`) use them.
        """
        lqr = self.solution(target)
        tau = lqr.point.torque - lqr.K @ self._deviation(estimate, lqr)
        return np.clip(tau, -self.torque_limits, self.torque_limits)

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """SB3-style ``predict`` with the filter memory as recurrent ``state``.

        Returns ``(actions, new_state)``; actions are normalised and saturated. The target is
        read from the observation at the start of an episode and kept in the memory (the
        float32 observation would otherwise give a slightly different target every step).
        """
        obs = np.asarray(observation, dtype=float)
        single = obs.ndim == 1
        y = np.atleast_2d(obs)
        batch = y.shape[0]
        width = self.nx + 4
        memory = None
        if state is not None:
            memory = np.array(state, dtype=float).reshape(batch, -1)
            if memory.shape[1] != width:
                raise ValueError(f"state must hold {width} numbers an env (estimate, torque, "
                                 f"target), got shape {np.shape(state)}")
        if episode_start is None or memory is None:
            start = np.full(batch, memory is None)
        else:
            start = np.broadcast_to(np.asarray(episode_start, dtype=bool).reshape(-1), (batch,))
        observed_targets = np.asarray(self.target_from_observation(y), dtype=float)
        new_memory = np.empty((batch, width))
        actions = np.empty((batch, 2), dtype=np.float32)
        for i in range(batch):
            if start[i]:
                target = np.array(self._key(observed_targets.reshape(batch, 2)[i]))
            else:
                target = memory[i, self.nx + 2:]
            lqr = self.solution(target)
            kf = self.kalman(target)
            x_star, tau_star = lqr.point.state, lqr.point.torque
            if start[i]:
                est = self._initial_estimate(x_star, y[i], target, kf)
            else:
                d = self._deviation(memory[i, : self.nx], lqr)
                tau_prev = memory[i, self.nx: self.nx + 2]
                prior = x_star + lqr.Ad @ d + lqr.Bd @ (tau_prev - tau_star)
                est = self._update(prior, y[i], target, kf)
            tau = self.control_torque(i, est, target, bool(start[i]))
            actions[i] = (tau / self.torque_limits).astype(np.float32)
            new_memory[i, : self.nx] = est
            new_memory[i, self.nx: self.nx + 2] = tau
            new_memory[i, self.nx + 2:] = target
        return (actions[0] if single else actions), new_memory
