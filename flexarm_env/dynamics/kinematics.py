"""Kinematics of the flexible arm: points on the links, tip B, the rigid-arm tip, OB (paper eq. 16)
and each link's tip deflections and twist in its own frame.

All functions take a batch of generalised coordinates ``q (B, nq)`` (a single ``(nq,)`` vector
also works and gives unbatched results). Tip B and the rigid-arm tip are compiled scalar loops
(:func:`~flexarm_env.dynamics.kernel.njit`; plain Python when numba is off): for the few rows an
environment step needs, numpy's per-call overhead dominates (three tip positions: about 30 us
through numpy, 2 us compiled).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from flexarm_env.dynamics.kernel import njit
from flexarm_env.dynamics.model import FlexArmModel


def _batch(q: np.ndarray) -> tuple[np.ndarray, bool]:
    q = np.asarray(q, dtype=float)
    return np.atleast_2d(q), q.ndim == 1


def link_points(model: FlexArmModel, q: np.ndarray, link: int, x: np.ndarray) -> np.ndarray:
    """World positions of the points at axial coordinates ``x`` of link ``link`` (0 or 1).

    Returns ``(B, len(x), 3)`` (or ``(len(x), 3)`` for one configuration). Uses the full FE
    shape functions, mapped through the modal basis when the model is reduced.
    """
    qb, single = _batch(q)
    x = np.atleast_1d(np.asarray(x, dtype=float))
    R1, R2, A, _ = model.frames(qb)
    elastic = qb[:, (model.layout.link1, model.layout.link2)[link]]
    shapes = model.meshes[link].shape(x)[:, :3, :]  # (P, 3, n_full)
    basis = model.bases[link]
    if basis is not None:
        shapes = shapes @ basis
    local = np.einsum("pak,Bk->Bpa", shapes, elastic)
    local[..., 0] += x
    R, origin = (R1, 0.0) if link == 0 else (R2, A[:, None, :])
    pts = np.einsum("Bab,Bpb->Bpa", R, local) + origin
    return pts[0] if single else pts


@njit(cache=True, inline="always")
def _tip(q, n1, Ta, Tpsi, a0, Tb, L2):
    """Tip B of one configuration ``q (>= nq,)`` as a 3-tuple: ``Rz(theta1) (a + Rt Rz(theta2)
    (L2 e1 + Tb q2))`` with ``a``, ``Rt`` link 1's tip point and rotation (:meth:`FlexArmModel
    .frames`)."""
    ax = ay = az = px = py = pz = 0.0
    for k in range(n1):
        x = q[2 + k]
        ax += Ta[0, k] * x
        ay += Ta[1, k] * x
        az += Ta[2, k] * x
        px += Tpsi[0, k] * x
        py += Tpsi[1, k] * x
        pz += Tpsi[2, k] * x
    lx = ly = lz = 0.0
    for k in range(Tb.shape[1]):
        x = q[2 + n1 + k]
        lx += Tb[0, k] * x
        ly += Tb[1, k] * x
        lz += Tb[2, k] * x
    lx += L2
    c, s = math.cos(q[1]), math.sin(q[1])
    lx, ly = c * lx - s * ly, s * lx + c * ly
    c, s = math.cos(px), math.sin(px)
    ly, lz = c * ly - s * lz, s * ly + c * lz
    c, s = math.cos(py), math.sin(py)
    lx, lz = c * lx + s * lz, c * lz - s * lx
    c, s = math.cos(pz), math.sin(pz)
    lx, ly = c * lx - s * ly, s * lx + c * ly
    lx += a0[0] + ax
    ly += a0[1] + ay
    lz += a0[2] + az
    c, s = math.cos(q[0]), math.sin(q[0])
    return c * lx - s * ly, s * lx + c * ly, lz


@njit(cache=True, inline="always")
def _rigid_tip(th1, th2, L1, L2):
    """Tip of the rigid arm at joint angles ``th1, th2`` as a 3-tuple."""
    a12 = th1 + th2
    return (L1 * math.cos(th1) + L2 * math.cos(a12), L1 * math.sin(th1) + L2 * math.sin(a12),
            0.0)


@njit(cache=True)
def _tips(q, n1, Ta, Tpsi, a0, Tb, L2):
    out = np.empty((q.shape[0], 3))
    for b in range(q.shape[0]):
        out[b, 0], out[b, 1], out[b, 2] = _tip(q[b], n1, Ta, Tpsi, a0, Tb, L2)
    return out


@njit(cache=True)
def _rigid_tips(theta, L1, L2):
    out = np.empty((theta.shape[0], 3))
    for b in range(theta.shape[0]):
        out[b, 0], out[b, 1], out[b, 2] = _rigid_tip(theta[b, 0], theta[b, 1], L1, L2)
    return out


@njit(cache=True)
def _tip_motion(states, h, n1, Ta, Tpsi, a0, Tb, L1, L2):
    batch, nx = states.shape
    nq = nx // 2
    out = np.empty((batch, 9))
    plus = np.empty(nq)
    minus = np.empty(nq)
    for b in range(batch):
        x = states[b]
        for i in range(nq):
            plus[i] = x[i] + h * x[nq + i]
            minus[i] = x[i] - h * x[nq + i]
        tip = _tip(x, n1, Ta, Tpsi, a0, Tb, L2)
        tp = _tip(plus, n1, Ta, Tpsi, a0, Tb, L2)
        tm = _tip(minus, n1, Ta, Tpsi, a0, Tb, L2)
        rigid = _rigid_tip(x[0], x[1], L1, L2)
        for r in range(3):
            out[b, r] = tip[r]
            out[b, 3 + r] = (tp[r] - tm[r]) / (2.0 * h)
            out[b, 6 + r] = rigid[r]
    return out


@functools.lru_cache(maxsize=16)
def _args(model: FlexArmModel) -> tuple:
    """``(n1, Ta, Tpsi, a0, Tb, L1, L2)`` of `model` for the compiled loops (built once)."""
    b1, b2 = model.bodies
    c = np.ascontiguousarray
    L1, L2 = (float(link.length) for link in model.config.links)
    return (int(b1.n), c(b1.tip_displacement, float), c(b1.tip_rotation, float),
            np.array([L1, 0.0, 0.0]), c(b2.tip_displacement, float), L1, L2)


def tip_position(model: FlexArmModel, q: np.ndarray) -> np.ndarray:
    """Tip B of the flexible arm (link 2's deformed tip) in world axes."""
    qb, single = _batch(q)
    n1, Ta, Tpsi, a0, Tb, _, L2 = _args(model)
    tip = _tips(np.ascontiguousarray(qb), n1, Ta, Tpsi, a0, Tb, L2)
    return tip[0] if single else tip


def tip_motion(model: FlexArmModel, states: np.ndarray, step: float) -> np.ndarray:
    """``(B, 3, 3)`` for states ``(B, nx)``: ``[:, 0]`` tip B, ``[:, 1]`` its velocity,
    ``[:, 2]`` the rigid-arm tip.

    The velocity is the central difference of :func:`tip_position` along ``qd``:
    ``(tip(q + step qd) - tip(q - step qd)) / (2 step)``. One compiled pass over the rows.
    """
    n1, Ta, Tpsi, a0, Tb, L1, L2 = _args(model)
    out = _tip_motion(np.ascontiguousarray(states, dtype=float), float(step), n1, Ta, Tpsi, a0,
                      Tb, L1, L2)
    return out.reshape(-1, 3, 3)


def rigid_tip_position(model: FlexArmModel, theta: np.ndarray) -> np.ndarray:
    """Tip of the rigid arm with the same joint angles ``theta (B, 2)``."""
    th = np.ascontiguousarray(np.atleast_2d(np.asarray(theta, dtype=float)))
    _, _, _, _, _, L1, L2 = _args(model)
    tip = _rigid_tips(th, L1, L2)
    return tip[0] if np.ndim(theta) == 1 else tip


@dataclass(frozen=True)
class TipDeflections:
    """Tip deflections of each link in its own hub frame [m] and tip twists [rad], shape (B,)."""

    inplane: tuple[np.ndarray, np.ndarray]
    outplane: tuple[np.ndarray, np.ndarray]
    twist: tuple[np.ndarray, np.ndarray]


def tip_deflections(model: FlexArmModel, q: np.ndarray) -> TipDeflections:
    """In-plane (local y) and out-of-plane (local z) tip displacement and tip twist per link."""
    qb, single = _batch(q)
    lay = model.layout
    inplane, outplane, twist = [], [], []
    for body, sl in zip(model.bodies, (lay.link1, lay.link2), strict=True):
        disp = qb[:, sl] @ body.tip_displacement.T
        rot = qb[:, sl] @ body.tip_rotation.T
        for out, val in ((inplane, disp[:, 1]), (outplane, disp[:, 2]), (twist, rot[:, 0])):
            out.append(val[0] if single else val)
    return TipDeflections(tuple(inplane), tuple(outplane), tuple(twist))


def ob_lengths(model: FlexArmModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``|OB|`` of the flexible arm and of the rigid arm at the same joint angles (eq. 16)."""
    qb, single = _batch(q)
    flex = np.linalg.norm(tip_position(model, qb), axis=-1)
    rigid = np.linalg.norm(rigid_tip_position(model, qb[:, :2]), axis=-1)
    return (flex[0], rigid[0]) if single else (flex, rigid)
