"""Linear-quadratic baselines for the flexible arm: LQR on the linearised coupled model.

The design follows :func:`control.dlqr` / :func:`control.dare` of python-control:

1. **Operating point.** For target joint angles ``theta*`` the arm rests at
   ``x* = [q*, 0]`` with ``q*`` = :meth:`FlexArmModel.static_equilibrium` (the elastic shape
   under gravity with the joints held) and the joints need the holding torque
   ``tau* = -f(q*, 0)[:2]`` (with ``qd = 0`` the equations of motion ``M qdd = f + tau`` are in
   equilibrium exactly when the joint rows of ``f`` are cancelled).
2. **Linearisation.** ``(A, B)`` = :meth:`FlexArmModel.linearize` at ``(x*, tau*)`` (exact
   complex-step Jacobians of ``xdot = f(x, tau)``).
3. **Discretisation.** Zero-order hold at the env's control period (the env holds each action
   for one period): ``expm([[A, B], [0, 0]] dt) = [[Ad, Bd], [0, I]]`` (:func:`zoh`).
4. **Riccati.** :func:`dlqr` solves the discrete algebraic Riccati equation with
   :func:`scipy.linalg.solve_discrete_are` and returns the gain, the solution and the
   closed-loop eigenvalues.

The weights ``Q`` and ``R`` have physical meaning (:class:`LQRWeights`, Bryson's rule: the
inverse square of the largest acceptable tip error, deflection, twist, rate and torque) and come
from ``configs/lqr.yaml`` keyed by env id, like rl-baselines3-zoo's hyperparameter files.

Two policies expose SB3's ``predict(obs, state=None, episode_start=None, deterministic=True)``:

* :class:`FullStateLQR` -- **privileged**: it reads the full model state (generalised
  coordinates and rates, which no sensor gives) from the environment, not from the
  observation. An upper bound for what linear feedback can do, not a deployable controller.
* :class:`OutputFeedbackLQR` -- the same gain on the estimate of a steady-state Kalman filter
  that sees only the env's observations (:func:`dlqe` gives its gain).

Both map the torque ``tau = tau* - K (x - x*)`` to the env's normalised actions
``tau / torque_limits`` and saturate them at ``[-1, 1]`` (the torque limits). Designs are
cached per target (``reach`` draws a new target every episode).

Only the public model API is used (:class:`FlexArmModel`, its layout, ``linearize``,
``static_equilibrium``, ``terms`` and :mod:`flexarm_env.dynamics.kinematics`); nothing here
re-derives physics.
"""

from __future__ import annotations

import math
import os
from collections import OrderedDict
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg

from flexarm_env.config import CONFIG_DIR, ConfigError, dataclass_from_mapping

__all__ = [
    "DEFAULT_CONFIG",
    "FILTERED_OBSERVATIONS",
    "ControllerConfig",
    "DiscretePlant",
    "FullStateLQR",
    "KalmanNoise",
    "KalmanSolution",
    "LQRSolution",
    "LQRWeights",
    "OperatingPoint",
    "OutputFeedbackLQR",
    "PDGains",
    "design_lqr",
    "discrete_plant",
    "dlqe",
    "dlqr",
    "load_controller_config",
    "observation_jacobian",
    "operating_point",
    "output_matrices",
    "zoh",
]

#: The controller config shipped with the project (``configs/lqr.yaml``, found installed or
#: in a checkout through :data:`flexarm_env.config.CONFIG_DIR`).
DEFAULT_CONFIG = os.path.join(str(CONFIG_DIR), "lqr.yaml")

#: Tip quantities in the order of :func:`output_matrices` (as the env's ``DEFLECTION_LABELS``).
TIP_QUANTITIES = ("inplane_1", "inplane_2", "outplane_1", "outplane_2", "twist_1", "twist_2")


# --------------------------------------------------------------------------------------------
# Matrix checks
# --------------------------------------------------------------------------------------------


def _matrix(name: str, value: Any, shape: tuple[int, int] | None = None) -> np.ndarray:
    """``value`` as a finite real 2-D float array (of ``shape`` if given), else ValueError."""
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real matrix, got {value!r}") from None
    if a.ndim != 2:
        raise ValueError(f"{name} must be 2-D, got an array of shape {a.shape}")
    if shape is not None and a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} has NaN or infinite entries")
    return a


def _symmetric(name: str, a: np.ndarray, definite: bool) -> np.ndarray:
    """Check that ``a`` is symmetric and positive (semi-)definite; return its symmetric part.

    Tolerances scale with ``max |a_ij|`` (as python-control's ``_check_shape`` and
    ``_is_symmetric`` do), so weights in any units pass.
    """
    scale = max(float(np.max(np.abs(a))), np.finfo(float).tiny)
    if np.max(np.abs(a - a.T)) > 1e-10 * scale:
        raise ValueError(f"{name} must be symmetric (max |{name} - {name}^T| = "
                         f"{np.max(np.abs(a - a.T)):.3g})")
    a = 0.5 * (a + a.T)
    low = float(np.min(np.linalg.eigvalsh(a)))
    if definite and low <= 0.0:
        raise ValueError(f"{name} must be positive definite (smallest eigenvalue {low:.3g})")
    if not definite and low < -1e-10 * scale:
        raise ValueError(f"{name} must be positive semi-definite (smallest eigenvalue "
                         f"{low:.3g})")
    return a


# --------------------------------------------------------------------------------------------
# Discretisation, LQR and Kalman gains
# --------------------------------------------------------------------------------------------


def zoh(A: Any, B: Any, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation of ``xdot = A x + B u`` over a period ``dt``.

    With the input held constant over each period,
    ``x[k+1] = Ad x[k] + Bd u[k]`` exactly, where

    .. math::

        \\exp\\left(\\begin{bmatrix} A & B \\\\ 0 & 0 \\end{bmatrix} \\Delta t\\right)
        = \\begin{bmatrix} A_d & B_d \\\\ 0 & I \\end{bmatrix}.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    dt : float
        Sampling period [s], > 0.

    Returns
    -------
    Ad : ndarray, shape (n, n)
    Bd : ndarray, shape (n, m)

    See Also
    --------
    scipy.signal.cont2discrete : the same with ``method="zoh"``.

    Examples
    --------
    >>> Ad, Bd = zoh([[0.0]], [[1.0]], 0.1)     # an integrator
    >>> float(Ad[0, 0]), round(float(Bd[0, 0]), 12)
    (1.0, 0.1)
    """
    A = _matrix("A", A)
    n = A.shape[0]
    if A.shape != (n, n):
        raise ValueError(f"A must be square, got shape {A.shape}")
    B = _matrix("B", B)
    if B.shape[0] != n:
        raise ValueError(f"B must have {n} rows (as A), got shape {B.shape}")
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a positive number of seconds, got {dt!r}")
    m = B.shape[1]
    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = A * dt
    aug[:n, n:] = B * dt
    E = scipy.linalg.expm(aug)
    return E[:n, :n], E[:n, n:]


def dlqr(A: Any, B: Any, Q: Any, R: Any, N: Any = None
         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Discrete-time linear-quadratic regulator.

    The state feedback ``u[k] = -K x[k]`` that minimises

    .. math::

        J = \\sum_{k=0}^{\\infty} x[k]^T Q x[k] + u[k]^T R u[k] + 2 x[k]^T N u[k]

    subject to ``x[k+1] = A x[k] + B u[k]``. ``X`` solves the discrete algebraic Riccati
    equation

    .. math::

        A^T X A - X - (A^T X B + N) (B^T X B + R)^{-1} (B^T X A + N^T) + Q = 0

    and ``K = (B^T X B + R)^{-1} (B^T X A + N^T)``, computed with :func:`numpy.linalg.solve`
    (never an explicit inverse).

    Parameters
    ----------
    A : array_like, shape (n, n)
        Dynamics matrix.
    B : array_like, shape (n, m)
        Input matrix.
    Q : array_like, shape (n, n)
        State weight, symmetric positive semi-definite.
    R : array_like, shape (m, m)
        Input weight, symmetric positive definite.
    N : array_like, shape (n, m), optional
        Cross weight (default zero).

    Returns
    -------
    K : ndarray, shape (m, n)
        State feedback gain.
    X : ndarray, shape (n, n)
        Solution of the Riccati equation (symmetric, positive semi-definite).
    E : ndarray, shape (n,)
        Closed-loop eigenvalues, ``eig(A - B K)``; all inside the unit circle.

    Raises
    ------
    ValueError
        For a wrong shape, a non-finite entry, a ``Q`` that is not symmetric positive
        semi-definite, an ``R`` that is not symmetric positive definite, or a problem with no
        stabilising solution (``(A, B)`` not stabilisable or ``(A, Q)`` not detectable).

    See Also
    --------
    control.dlqr : python-control's function of the same name and convention.
    scipy.linalg.solve_discrete_are

    Examples
    --------
    A scalar integrator ``x[k+1] = x[k] + u[k]`` with ``Q = R = 1``: ``X`` solves
    ``X^2 - X - 1 = 0``, the golden ratio.

    >>> K, X, E = dlqr([[1.0]], [[1.0]], [[1.0]], [[1.0]])
    >>> round(float(X[0, 0]), 12), round(float(K[0, 0]), 12)
    (1.61803398875, 0.61803398875)
    """
    A = _matrix("A", A)
    n = A.shape[0]
    if A.shape != (n, n):
        raise ValueError(f"A must be square, got shape {A.shape}")
    B = _matrix("B", B)
    if B.shape[0] != n:
        raise ValueError(f"B must have {n} rows (as A), got shape {B.shape}")
    m = B.shape[1]
    Q = _symmetric("Q", _matrix("Q", Q, (n, n)), definite=False)
    R = _symmetric("R", _matrix("R", R, (m, m)), definite=True)
    N = np.zeros((n, m)) if N is None else _matrix("N", N, (n, m))
    X = _solve_dare(A, B, Q, R, N)
    K = np.linalg.solve(B.T @ X @ B + R, B.T @ X @ A + N.T)
    E = np.linalg.eigvals(A - B @ K)
    return K, X, E


def _dare_residual(A, B, Q, R, N, X) -> float:
    """Relative residual of the discrete algebraic Riccati equation at ``X``."""
    G = B.T @ X @ A + N.T
    res = A.T @ X @ A - X - G.T @ np.linalg.solve(B.T @ X @ B + R, G) + Q
    scale = max(1.0, float(np.max(np.abs(Q))), float(np.max(np.abs(X))))
    return float(np.max(np.abs(res))) / scale


def _sda(A, B, Q, R, N, max_iter: int = 100, tol: float = 1e-14) -> np.ndarray:
    """Stabilising DARE solution by the structure-preserving doubling algorithm.

    Chu, Fan, Lin and Wang, "Structure-preserving algorithms for periodic discrete-time
    algebraic Riccati equations", Int. J. Control 77(8), 2004 (the non-periodic case): with
    ``Ak = A - B R^-1 N^T``, ``G = B R^-1 B^T``, ``H = Q - N R^-1 N^T``, iterate
    ``W = I + G H``, ``A <- A W^-1 A``, ``G <- G + A W^-1 G A^T``,
    ``H <- H + A^T H W^-1 A``; ``H`` converges quadratically to ``X``.
    """
    n = A.shape[0]
    Ak = A - B @ np.linalg.solve(R, N.T)
    G = B @ np.linalg.solve(R, B.T)
    H = Q - N @ np.linalg.solve(R, N.T)
    I = np.eye(n)
    for _ in range(max_iter):
        W = I + G @ H
        WA = np.linalg.solve(W, Ak)
        WG = np.linalg.solve(W, G)
        H_new = H + Ak.T @ H @ WA
        G = G + Ak @ WG @ Ak.T
        Ak = Ak @ WA
        H_new = 0.5 * (H_new + H_new.T)
        G = 0.5 * (G + G.T)
        done = np.max(np.abs(H_new - H)) <= tol * max(1.0, float(np.max(np.abs(H_new))))
        H = H_new
        if done or not np.all(np.isfinite(H)):
            break
    return H


def _solve_dare(A, B, Q, R, N) -> np.ndarray:
    """The stabilising DARE solution, checked.

    :func:`scipy.linalg.solve_discrete_are` (with and without balancing: its Schur reordering
    fails on some badly scaled flexible-arm problems where the other succeeds), then the
    doubling algorithm :func:`_sda`. A candidate is accepted when its residual is small and
    ``A - B K`` is stable.
    """
    errors = []
    candidates = (
        lambda: scipy.linalg.solve_discrete_are(A, B, Q, R, s=N),
        lambda: scipy.linalg.solve_discrete_are(A, B, Q, R, s=N, balanced=False),
        lambda: _sda(A, B, Q, R, N),
    )
    for solve in candidates:
        try:
            with np.errstate(all="ignore"):
                X = solve()
        except (np.linalg.LinAlgError, ValueError) as exc:
            errors.append(str(exc).split(";")[0])
            continue
        if not np.all(np.isfinite(X)):
            errors.append("non-finite solution")
            continue
        X = 0.5 * (X + X.T)
        K = np.linalg.solve(B.T @ X @ B + R, B.T @ X @ A + N.T)
        radius = float(np.max(np.abs(np.linalg.eigvals(A - B @ K))))
        residual = _dare_residual(A, B, Q, R, N, X)
        if radius < 1.0 and residual < 1e-6:
            return X
        errors.append(f"candidate with residual {residual:.2g} and closed-loop spectral "
                      f"radius {radius:.6g}")
    raise ValueError("the Riccati equation has no stabilising solution ((A, B) must be "
                     "stabilisable and (A, Q) detectable): " + "; ".join(errors))


def dlqe(A: Any, G: Any, C: Any, QN: Any, RN: Any
         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Steady-state discrete Kalman filter (current-estimate form).

    For ``x[k+1] = A x[k] + B u[k] + G w[k]``, ``y[k] = C x[k] + v[k]`` with white noises of
    covariances ``E[w w^T] = QN`` and ``E[v v^T] = RN``, the filter

    .. math::

        \\hat x^-[k] = A \\hat x[k-1] + B u[k-1], \\qquad
        \\hat x[k] = \\hat x^-[k] + L (y[k] - C \\hat x^-[k])

    has the prior covariance ``P`` solving the dual Riccati equation
    ``P = A P A^T - A P C^T (C P C^T + RN)^{-1} C P A^T + G QN G^T`` and the gain
    ``L = P C^T (C P C^T + RN)^{-1}`` (computed with :func:`numpy.linalg.solve`).

    Parameters
    ----------
    A : array_like, shape (n, n)
    G : array_like, shape (n, g)
        Process noise input.
    C : array_like, shape (p, n)
        Output matrix.
    QN : array_like, shape (g, g)
        Process noise covariance, symmetric positive semi-definite.
    RN : array_like, shape (p, p)
        Measurement noise covariance, symmetric positive definite.

    Returns
    -------
    L : ndarray, shape (n, p)
        Filter gain.
    P : ndarray, shape (n, n)
        Steady-state prior (one-step prediction) error covariance.
    E : ndarray, shape (n,)
        Eigenvalues of the estimation error dynamics ``(I - L C) A``; inside the unit circle.

    Raises
    ------
    ValueError
        As :func:`dlqr` (``(A, C)`` must be detectable and ``(A, G QN^{1/2})`` stabilisable).

    See Also
    --------
    control.dlqe : python-control's function (which returns the same ``L`` and ``P``).

    Examples
    --------
    A random walk observed in noise, ``QN = RN = 1``: ``P`` is the golden ratio again.

    >>> L, P, E = dlqe([[1.0]], [[1.0]], [[1.0]], [[1.0]], [[1.0]])
    >>> round(float(P[0, 0]), 12), round(float(L[0, 0]), 12)
    (1.61803398875, 0.61803398875)
    """
    A = _matrix("A", A)
    n = A.shape[0]
    if A.shape != (n, n):
        raise ValueError(f"A must be square, got shape {A.shape}")
    G = _matrix("G", G)
    if G.shape[0] != n:
        raise ValueError(f"G must have {n} rows (as A), got shape {G.shape}")
    C = _matrix("C", C)
    if C.shape[1] != n:
        raise ValueError(f"C must have {n} columns (as A), got shape {C.shape}")
    QN = _symmetric("QN", _matrix("QN", QN, (G.shape[1], G.shape[1])), definite=False)
    RN = _symmetric("RN", _matrix("RN", RN, (C.shape[0], C.shape[0])), definite=True)
    try:
        P = _solve_dare(A.T, C.T, G @ QN @ G.T, RN, np.zeros(C.T.shape))
    except ValueError as exc:
        raise ValueError(f"Kalman filter: {exc} (here: (A, C) detectable)") from None
    L = np.linalg.solve(C @ P @ C.T + RN, C @ P).T
    E = np.linalg.eigvals((np.eye(n) - L @ C) @ A)
    return L, P, E


# --------------------------------------------------------------------------------------------
# Configuration (configs/lqr.yaml)
# --------------------------------------------------------------------------------------------


def _bound(default: Any) -> Any:
    return field(default=default, metadata={"gt": 0})


@dataclass(frozen=True)
class LQRWeights:
    """Bryson's-rule LQR weights: each entry is the largest acceptable value of a quantity.

    A quantity ``z_i = C_i (x - x*)`` with acceptable maximum ``z_i,max`` adds
    ``C_i^T C_i / z_i,max^2`` to ``Q``; a None entry leaves it out. All deviations are from the
    operating point (the target at rest under gravity), so the deflection weights act on the
    vibration about the static sag, not on the sag itself.

    Attributes
    ----------
    tip : float or None
        Tip B position error per world axis [m].
    joint_angle : float or None
        Joint angle errors [rad] (needed where the tip alone does not fix the joints, e.g. the
        stretched-out arm).
    joint_rate : float or None
        Joint rates [rad/s].
    inplane, outplane : float or None
        In-plane and out-of-plane tip deflection of each link in its own frame [m].
    twist : float or None
        Tip twist of each link [rad].
    inplane_rate, outplane_rate : float or None
        Their rates [m/s].
    twist_rate : float or None
        [rad/s].
    torque : float
        Acceptable torque as a fraction of each joint's limit; ``R = diag(1 / (torque *
        tau_max,i)^2)``.
    """

    tip: float | None = _bound(0.01)
    joint_angle: float | None = _bound(0.05)
    joint_rate: float | None = _bound(2.0)
    inplane: float | None = _bound(0.002)
    outplane: float | None = _bound(2e-4)
    twist: float | None = _bound(0.005)
    inplane_rate: float | None = _bound(0.05)
    outplane_rate: float | None = _bound(0.01)
    twist_rate: float | None = _bound(0.1)
    torque: float = _bound(1.0)


@dataclass(frozen=True)
class KalmanNoise:
    """Noise model of the steady-state Kalman filter of :class:`OutputFeedbackLQR`.

    The env's observations are noise-free, so these are design choices, not sensor data: they
    set how fast the filter trusts the observation over its model (and absorb the float32
    rounding of the observation and the linearisation error of the model).

    Attributes
    ----------
    torque : float
        Standard deviation of an unmodelled joint torque disturbance, constant over a control
        period, as a fraction of each joint's torque limit; enters through ``Bd``.
    state : float
        Standard deviation of a white disturbance on every state per period, in state units
        (rad, rad/s, modal units); keeps the filter Riccati equation well posed.
    observation : float
        Standard deviation of each (scaled, order-one) observation entry.
    """

    torque: float = _bound(0.05)
    state: float = _bound(1e-5)
    observation: float = _bound(1e-3)


@dataclass(frozen=True)
class PDGains:
    """Joint PD baseline (``agents.baselines.PDPolicy``) with gravity compensation.

    Each joint is tuned as a rigid inertia ``M_ii`` (the mass matrix at the target):
    ``kp = M_ii omega^2``, ``kd = 2 zeta omega M_ii`` with ``omega = 2 pi frequency``.

    Attributes
    ----------
    frequency : float
        Closed-loop natural frequency of each joint [Hz].
    damping_ratio : float
    """

    frequency: float = _bound(1.0)
    damping_ratio: float = _bound(1.0)


@dataclass(frozen=True)
class ControllerConfig:
    """One env id's entry of ``configs/lqr.yaml``.

    Attributes
    ----------
    weights : LQRWeights
        LQR weights (the ``reach`` task, and any task without its own).
    suppress_weights : LQRWeights or None
        LQR weights for the ``suppress`` task (None: `weights`). Holding the joints stiffly
        against a released deflection stiffens the arm into its clamped modes; vibration
        suppression wants looser joint and tip weights and heavier deflection weights.
    kalman : KalmanNoise
        Filter noise model of ``lqr-output`` (``reach``, and any task without its own).
    suppress_kalman : KalmanNoise or None
        The same for ``suppress`` (None: `kalman`).
    pd : PDGains
    """

    weights: LQRWeights = LQRWeights()
    suppress_weights: LQRWeights | None = None
    kalman: KalmanNoise = KalmanNoise()
    suppress_kalman: KalmanNoise | None = None
    pd: PDGains = PDGains()

    def weights_for(self, task: str | None) -> LQRWeights:
        """The LQR weights of `task` (``"reach"``, ``"suppress"`` or None)."""
        if task == "suppress" and self.suppress_weights is not None:
            return self.suppress_weights
        return self.weights

    def kalman_for(self, task: str | None) -> KalmanNoise:
        """The filter noise model of `task` (``"reach"``, ``"suppress"`` or None)."""
        if task == "suppress" and self.suppress_kalman is not None:
            return self.suppress_kalman
        return self.kalman


def load_controller_config(env_id: str, path: str | os.PathLike[str] | None = None
                           ) -> ControllerConfig:
    """The controller settings of ``env_id`` from a YAML file keyed by env id.

    Parameters
    ----------
    env_id : str
        For example ``"FlexArm2BT-v0"``.
    path : str or path-like, optional
        Default :data:`DEFAULT_CONFIG` (``configs/lqr.yaml``).

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ConfigError
        For invalid YAML, a missing env id or an invalid entry (the message names the key).
    """
    import yaml

    name = os.fspath(path) if path is not None else DEFAULT_CONFIG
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
        return dataclass_from_mapping(ControllerConfig, data[env_id] or {}, env_id)
    except ConfigError as exc:
        raise exc.from_source(name) from None


# --------------------------------------------------------------------------------------------
# Operating point and linearisation of the arm
# --------------------------------------------------------------------------------------------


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

    Returns a dict of ``(k, nx)`` matrices keyed like :class:`LQRWeights`: ``tip`` (3, the
    Jacobian of tip B by central differences of
    :func:`~flexarm_env.dynamics.kinematics.tip_position` at ``q``), ``joint_angle``,
    ``joint_rate`` (2 each), ``inplane``, ``outplane``, ``twist`` and their ``*_rate`` (2 each,
    one row per link; tip deflections are linear in the elastic coordinates,
    :func:`~flexarm_env.dynamics.kinematics.tip_deflections`).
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


def weight_matrices(model: Any, q: np.ndarray, weights: LQRWeights,
                    torque_limits: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``Q (nx, nx)`` and ``R (2, 2)`` of :class:`LQRWeights` at coordinates ``q``."""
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
class DiscretePlant:
    """The arm linearised at rest at one operating point and discretised by zero-order hold.

    Attributes
    ----------
    point : OperatingPoint
    A, B : ndarray
        Continuous-time Jacobians at the operating point (:meth:`FlexArmModel.linearize`).
    Ad, Bd : ndarray
        Their zero-order-hold discretisation at ``dt`` (:func:`zoh`).
    dt : float
    """

    point: OperatingPoint
    A: np.ndarray
    B: np.ndarray
    Ad: np.ndarray
    Bd: np.ndarray
    dt: float


@dataclass(frozen=True, eq=False)
class LQRSolution(DiscretePlant):
    """An LQR design about one operating point (see :func:`design_lqr`): the
    :class:`DiscretePlant` it was designed on (``point``, ``A``, ``B``, ``Ad``, ``Bd``, ``dt``)
    and the design.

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


def discrete_plant(model: Any, theta: Any, dt: float) -> DiscretePlant:
    """:class:`DiscretePlant` of the arm at rest at joint angles ``theta`` (2,)."""
    point = operating_point(model, theta)
    A, B = model.linearize(point.state, point.torque)
    Ad, Bd = zoh(A, B, dt)
    return DiscretePlant(point=point, A=A, B=B, Ad=Ad, Bd=Bd, dt=float(dt))


def design_lqr(model: Any, theta: Any, dt: float, torque_limits: Any,
               weights: LQRWeights | None = None) -> LQRSolution:
    """LQR about the arm at rest at ``theta``, discretised by zero-order hold at ``dt``.

    Minimises ``sum_k dx[k]^T Q dx[k] + dtau[k]^T R dtau[k]`` with ``dx = x - x*`` and
    ``dtau = tau - tau*`` on ``dx[k+1] = Ad dx[k] + Bd dtau[k]`` (:func:`zoh` of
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


@dataclass(frozen=True, eq=False)
class KalmanSolution:
    """The steady-state filter of :class:`OutputFeedbackLQR` about one operating point.

    Attributes
    ----------
    C : ndarray (p, nx)
        Jacobian of the filtered observation entries at the operating point.
    L : ndarray (nx, p)
        Filter gain (current-estimate form, :func:`dlqe`).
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


def _wrap(angle: np.ndarray) -> np.ndarray:
    return np.remainder(angle + np.pi, 2.0 * np.pi) - np.pi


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
        t = _wrap(np.asarray(theta, dtype=float))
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
        dx[..., :2] = _wrap(dx[..., :2])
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
        Selects the weights (:meth:`ControllerConfig.weights_for`); :meth:`from_env` passes
        the env's task.

    Notes
    -----
    Control law, with ``x*``, ``tau*`` the target's rest state and holding torque
    (:func:`operating_point`) and ``K`` from :func:`design_lqr`:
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
        """Build one for a FlexArm env (single or natively batched), reading its state.

        Uses ``env.unwrapped.model``, ``control_period``, ``torque_limits`` and the privileged
        accessors ``states()`` / ``target_theta`` of the env (see :func:`agents.envutils`).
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
#: the OB error) turn with the arm: a constant gain designed with their Jacobian at the
#: target reads them with the wrong sign on large moves, where the estimate then diverged
#: (fed every entry, the filter let 48 % of ``reach`` episodes end at the link-rate limit).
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
    LQR's) with the constant gain ``L`` of :func:`dlqe`; the innovation uses the env's own
    (nonlinear) observation function at the prior estimate, ``y - h(x^-)``, with the
    joint-angle errors wrapped (`periods`):

    .. math::

        x^-[k] = x^* + A_d (\\hat x[k-1] - x^*) + B_d (\\tau[k-1] - \\tau^*), \\quad
        \\hat x[k] = x^-[k] + L (y[k] - h(x^-[k])), \\quad
        \\tau[k] = \\mathrm{sat}(\\tau^* - K (\\hat x[k] - x^*)).

    Noise covariances (:class:`KalmanNoise`, ``configs/lqr.yaml``): process
    ``W = Bd diag((sigma_tau tau_max)^2) Bd^T + sigma_x^2 I`` (an unmodelled torque disturbance
    and a small white state disturbance), measurement ``V = sigma_y^2 I`` in observation units.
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
        (:meth:`ControllerConfig.kalman_for`).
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
