"""Kinematics of the flexible arm: points on the links, tip B, the rigid-arm tip, OB (paper eq. 16)
and each link's tip deflections and twist in its own frame.

All functions take a batch of generalised coordinates ``q (B, nq)`` (a single ``(nq,)`` vector
also works and gives unbatched results). Tip B and its velocity come from the compiled kernel
(:func:`~flexarm_env.dynamics.kernel.tip_motion_batch`, the same frame chain as its equations
of motion): for the few rows an environment step needs, numpy's per-call overhead would
dominate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flexarm_env.dynamics import kernel
from flexarm_env.dynamics.model import FlexArmModel


def _batch(q: np.ndarray) -> tuple[np.ndarray, bool]:
    q = np.asarray(q, dtype=float)
    return np.atleast_2d(q), q.ndim == 1


def link_points(model: FlexArmModel, q: np.ndarray, link: int, x: np.ndarray) -> np.ndarray:
    """World positions of the points at axial coordinates ``x`` of link ``link`` (0 or 1).

    Returns ``(B, len(x), 3)`` (or ``(len(x), 3)`` for one configuration). Uses the full FE
    shape functions, mapped through the modal basis when the model is reduced, and the
    foreshortening ``-1/2 q^T H(x) q`` along the link axis when the model keeps it.
    """
    qb, single = _batch(q)
    x = np.atleast_1d(np.asarray(x, dtype=float))
    R1, R2, A, _ = model.frames(qb)
    elastic = qb[:, (model.layout.link1, model.layout.link2)[link]]
    mesh = model.meshes[link]
    shapes = mesh.shape(x)[:, :3, :]  # (P, 3, n_full)
    basis = model.bases[link]
    if basis is not None:
        shapes = shapes @ basis
    local = np.einsum("pak,Bk->Bpa", shapes, elastic)
    local[..., 0] += x
    if model.geometric_stiffening:
        H = mesh.shortening(x)
        if basis is not None:
            H = basis.T @ H @ basis
        local[..., 0] -= 0.5 * np.einsum("Bk,pkl,Bl->Bp", elastic, H, elastic)
    R, origin = (R1, 0.0) if link == 0 else (R2, A[:, None, :])
    pts = np.einsum("Bab,Bpb->Bpa", R, local) + origin
    return pts[0] if single else pts


def tip_position(model: FlexArmModel, q: np.ndarray) -> np.ndarray:
    """Tip B of the flexible arm (link 2's deformed tip) in world axes."""
    qb, single = _batch(q)
    states = np.concatenate([qb, np.zeros_like(qb)], axis=1)
    tip = kernel.tip_motion_batch(states, 1.0, kernel.params(model))[:, :3]
    return tip[0] if single else tip


def tip_motion(model: FlexArmModel, states: np.ndarray, step: float) -> np.ndarray:
    """``(B, 3, 3)`` for states ``(B, nx)``: ``[:, 0]`` tip B, ``[:, 1]`` its velocity,
    ``[:, 2]`` the rigid-arm tip.

    The velocity is the central difference of :func:`tip_position` along ``qd``:
    ``(tip(q + step qd) - tip(q - step qd)) / (2 step)``. One compiled pass over the rows.
    """
    X = np.ascontiguousarray(np.atleast_2d(states), dtype=float)
    return kernel.tip_motion_batch(X, step, kernel.params(model)).reshape(-1, 3, 3)


def rigid_tip_position(model: FlexArmModel, theta: np.ndarray) -> np.ndarray:
    """Tip of the rigid arm with the same joint angles ``theta (B, 2)``."""
    th = np.atleast_2d(np.asarray(theta, dtype=float))
    L1, L2 = (float(link.length) for link in model.config.links)
    a12 = th[:, 0] + th[:, 1]
    tip = np.stack([L1 * np.cos(th[:, 0]) + L2 * np.cos(a12),
                    L1 * np.sin(th[:, 0]) + L2 * np.sin(a12), np.zeros_like(a12)], axis=-1)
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


def _fields(mesh, basis: np.ndarray | None, x: np.ndarray, h: float) -> np.ndarray:
    """Rows ``(u, v, w, phi)`` and ``h (u', v', w', phi')`` at ``x`` of a link's coordinates
    (through the reduced `basis` where there is one): ``(8 len(x), n)``."""
    rows = np.concatenate([mesh.shape(x, 0), h * mesh.shape(x, 1)], axis=1)
    rows = rows.reshape(-1, rows.shape[-1])
    return rows if basis is None else rows @ basis


def transfer_matrix(source: FlexArmModel, target: FlexArmModel,
                    points_per_element: int = 8) -> np.ndarray:
    """``T (target.nq, source.nq)``: generalised coordinates of `target` from those of
    `source`, two discretisations of the same arm (another mesh, element or reduced basis).

    The joint angles carry over; each link's elastic coordinates are the least-squares fit of
    `target`'s displacement and slope fields ``(u, v, w, phi)`` and ``h (u', v', w', phi')``
    (``h`` `target`'s element length) to `source`'s, at `points_per_element` Gauss points of
    every `target` element. A field `target` can hold (a finer mesh of the same element) is
    reproduced to the fit's accuracy; one it cannot is projected. The map is linear, so it
    serves velocities too (:func:`transfer_state`).

    Raises
    ------
    ValueError
        If the links' lengths differ.
    """
    T = np.zeros((target.nq, source.nq))
    T[:2, :2] = np.eye(2)
    for link in (0, 1):
        s_mesh, t_mesh = source.meshes[link], target.meshes[link]
        if not np.isclose(s_mesh.length, t_mesh.length, rtol=1e-12, atol=0.0):
            raise ValueError(f"link {link + 1} is {s_mesh.length} m long in the source model "
                             f"and {t_mesh.length} m in the target: not the same arm")
        x, _ = t_mesh.gauss_points(points_per_element)
        h = t_mesh.element_length
        fit = np.linalg.lstsq(_fields(t_mesh, target.bases[link], x, h),
                              _fields(s_mesh, source.bases[link], x, h), rcond=None)[0]
        t_slice = (target.layout.link1, target.layout.link2)[link]
        s_slice = (source.layout.link1, source.layout.link2)[link]
        T[t_slice, s_slice] = fit
    return T


def transfer_state(source: FlexArmModel, target: FlexArmModel, state: np.ndarray
                   ) -> np.ndarray:
    """`state` ``(nx,)`` or ``(B, nx)`` of `source` as a state of `target`: positions and
    velocities through :func:`transfer_matrix` (the same arm's deformed shape and its rate on
    the other discretisation)."""
    x = np.asarray(state, dtype=float)
    if x.shape[-1] != source.nx:
        raise ValueError(f"state must have {source.nx} entries (the source model's nx), "
                         f"got shape {x.shape}")
    T = transfer_matrix(source, target)
    nq = source.nq
    return np.concatenate([x[..., :nq] @ T.T, x[..., nq:] @ T.T], axis=-1)
