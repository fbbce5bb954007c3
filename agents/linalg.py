"""Matrix checks, zero-order hold and the discrete Riccati equations of LQR and Kalman design.

What scipy does is scipy's: :func:`zoh` is :func:`scipy.signal.cont2discrete` and the Riccati
equations are solved by :func:`scipy.linalg.solve_discrete_are`; this module adds the input
checks (shapes, finiteness, symmetry and definiteness, with a message naming the matrix), the
gains and closed-loop eigenvalues in python-control's conventions (:func:`dlqr`, :func:`dlqe`),
and the fallbacks of ``_solve_dare`` for the arm's problems on which scipy's solver fails:
the same solver without balancing, then the structure-preserving doubling algorithm
(:func:`_sda`). Every solution is checked (residual and closed-loop stability) before use.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import scipy.linalg
import scipy.signal

__all__ = ["dlqe", "dlqr", "zoh"]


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


def _system(A: Any, B: Any, name: str) -> tuple[np.ndarray, np.ndarray]:
    """``A`` square and ``B`` (called `name`) with as many rows, both checked by
    :func:`_matrix`, else ValueError."""
    A = _matrix("A", A)
    n = A.shape[0]
    if A.shape != (n, n):
        raise ValueError(f"A must be square, got shape {A.shape}")
    B = _matrix(name, B)
    if B.shape[0] != n:
        raise ValueError(f"{name} must have {n} rows (as A), got shape {B.shape}")
    return A, B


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
    scipy.signal.cont2discrete : which computes it (``method="zoh"``); this adds the checks.

    Examples
    --------
    >>> Ad, Bd = zoh([[0.0]], [[1.0]], 0.1)     # an integrator
    >>> float(Ad[0, 0]), round(float(Bd[0, 0]), 12)
    (1.0, 0.1)
    """
    A, B = _system(A, B, "B")
    n = A.shape[0]
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a positive number of seconds, got {dt!r}")
    m = B.shape[1]
    Ad, Bd, *_ = scipy.signal.cont2discrete((A, B, np.zeros((1, n)), np.zeros((1, m))), dt,
                                            method="zoh")
    return Ad, Bd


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
    (never an explicit inverse). ``X`` is :func:`scipy.linalg.solve_discrete_are`'s; where
    scipy fails or its solution is not stabilising, the same without balancing, then the
    structure-preserving doubling algorithm; the first solution with a relative residual
    below 1e-6 and a stable closed loop is used.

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
    A, B = _system(A, B, "B")
    n = A.shape[0]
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
    """The stabilising solution ``X`` of the DARE of :func:`dlqr` (arrays already checked).

    Tries :func:`scipy.linalg.solve_discrete_are`, then the same without balancing, then the
    doubling algorithm :func:`_sda`, and returns the first candidate whose relative residual is
    below 1e-6 and whose closed loop ``A - B K`` is stable. The fallbacks are there because
    scipy's Schur reordering fails on some of the arm's ``suppress`` designs (balanced, and for
    the bending-torsion arm unbalanced too; ``tests/test_agents_lqr.py`` shows both on the
    arms' matrices).

    Raises
    ------
    ValueError
        If no candidate is accepted (the message lists why each was rejected).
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
    A, G = _system(A, G, "G")
    n = A.shape[0]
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
