"""Reduced bases of the links (:class:`~flexarm_env.dynamics.model.FlexArmModel`'s ``basis``):
clamped link modes (``"clamped"``) and each link's share of the arm's lowest modes over elbow
angles (``"coupled"``); the arm's mass matrix and frequencies at rest, which they are checked
with. Measured errors of each basis are in ``docs/model_reduction.md``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg

from flexarm_env.dynamics.body import body_terms
from flexarm_env.dynamics.rotations import rot_z
from flexarm_env.fem.link import DEFORMATION_KINDS
from flexarm_env.fem.modal import LABELS, solve_modes

if TYPE_CHECKING:
    from flexarm_env.dynamics.model import FlexArmModel

__all__ = ["BASES", "COUPLED_ANGLES", "FAMILIES", "arm_mass_at_rest", "coupled_basis",
           "family_frequencies", "family_split_bound", "link_mode_counts", "loaded_link1_mass",
           "modal_basis", "rest_frequencies"]

#: Reduced bases of :class:`~flexarm_env.dynamics.model.FlexArmModel` (its ``basis`` keyword).
BASES = ("clamped", "coupled")

#: Elbow angles [rad] whose coupled arm modes span the ``"coupled"`` basis (``[0, pi]``; the
#: span of each deformation kind is the same at ``-theta2``, the arm's mirror image).
COUPLED_ANGLES = np.linspace(0.0, np.pi, 13)
#: The largest fraction of its snapshots' strain energy a link's basis of one deformation kind
#: may leave out: the ``"coupled"`` basis spans the arm's lowest ``m`` modes, ``m`` the largest
#: (up to the number of coordinates) at which every kept kind's truncation stays within it.
#: The env arms' bases leave out at most 5.7 % at ``m`` = their coordinates; requesting more
#: modes of a kind than the arm's lowest modes need (5,5,3 a link on FlexArm2BT-v0: 44 % of
#: link 2's in-plane snapshots at ``m`` = 26) would otherwise trade the lowest modes' shapes
#: for a compromise over many high ones, and the basis would not converge.
COUPLED_DISCARD = 0.1
#: A direction of a link's snapshots whose singular value is below this fraction of their
#: spread (Frobenius norm) counts as empty; the link's lowest clamped modes fill those.
EMPTY_DIRECTION = 1e-6


def modal_basis(K: np.ndarray, M: np.ndarray, dof_kinds: tuple[str, ...],
                counts: dict[str, int]) -> tuple[np.ndarray, tuple[str, ...], np.ndarray]:
    """The lowest ``counts[kind]`` modes of each deformation kind of one clamped link.

    Returns the basis (n, k) with mass-normalised columns sorted by frequency, their kinds and
    their frequencies [Hz]. Raises ``ValueError`` if the mesh has fewer modes of a kind.
    """
    result = solve_modes(K, M, dof_kinds=dof_kinds)
    freqs, shapes = result.frequencies_hz, result.shapes
    kind_of_label = {label: kind for kind, label in LABELS.items()}
    labels = [kind_of_label.get(label, label) for label in result.labels]
    chosen = []
    for kind in DEFORMATION_KINDS:
        want = int(counts.get(kind, 0))
        if want == 0:
            continue
        idx = [j for j, lab in enumerate(labels) if lab == kind][:want]
        if len(idx) < want:
            raise ValueError(f"the mesh has only {len(idx)} {kind} modes, {want} requested "
                             f"(use a finer mesh or fewer {kind} modes)")
        chosen.extend(idx)
    chosen.sort()
    return shapes[:, chosen], tuple(labels[j] for j in chosen), np.asarray(freqs)[chosen]


def link_mode_counts(modes, index: int) -> dict[str, int]:
    """The mode counts of link ``index`` from a dict (both links) or a pair of dicts."""
    return dict(modes[index]) if isinstance(modes, (tuple, list)) else dict(modes)


def loaded_link1_mass(full) -> np.ndarray:
    """Link 1's elastic mass with everything outboard (straight, rigid) lumped at its tip."""
    z2 = np.zeros((1, full[1].n))
    M_b2 = body_terms(full[1], z2, z2, np.zeros((1, 3)), np.zeros((1, 3)),
                      np.zeros((1, 3)))[0]
    tip_map = np.vstack([full[0].tip_displacement, full[0].tip_rotation])
    return full[0].M_uu + tip_map.T @ M_b2[0, :6, :6] @ tip_map


def arm_mass_at_rest(full, theta2: float, joint2_free: bool = False) -> np.ndarray:
    """Mass matrix of the undeformed arm at elbow angle ``theta2`` with joint 1 held.

    ``full`` are both links' :class:`BodyInvariants`. Rows and columns are ``[q1, q2]`` with
    joint 2 held and ``[theta2, q1, q2]`` with it free: :meth:`FlexArmModel.mass_matrix` at
    ``q = (theta1, theta2, 0, 0)`` restricted to those coordinates.
    """
    b1, b2 = full
    n1, n2 = b1.n, b2.n
    z2 = np.zeros((1, n2))
    M_b2 = body_terms(b2, z2, z2, np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 3)))[0][0]
    Rz2t = rot_z(np.array([float(theta2)]))[0].T
    off = 1 if joint2_free else 0
    J = np.zeros((6 + n2, off + n1 + n2))
    J[0:3, off:off + n1] = Rz2t @ b1.tip_displacement
    J[3:6, off:off + n1] = Rz2t @ b1.tip_rotation
    if joint2_free:
        J[5, 0] = 1.0
    J[6:, off + n1:] = np.eye(n2)
    M = J.T @ M_b2 @ J
    M[off:off + n1, off:off + n1] += b1.M_uu
    return 0.5 * (M + M.T)


def coupled_basis(full, counts: tuple[dict[str, int], dict[str, int]],
                  angles: np.ndarray = COUPLED_ANGLES):
    """Link bases spanning each link's share of the arm's lowest coupled modes.

    At each elbow angle of ``angles``, with joint 1 held and joint 2 held or free, the arm's
    lowest ``m`` modes at rest are split into the links' parts, each scaled by ``1 / omega``
    (equal strain energies) and split by deformation kind. A link's basis of a kind spans the
    dominant ``counts[link][kind]`` directions of those parts in the link's stiffness norm
    (SVD); the link's own lowest clamped modes fill directions the parts leave empty. ``m`` is
    the total of ``counts``, or fewer where a kind's directions would leave more than
    :data:`COUPLED_DISCARD` of its parts' energy out (counts that do not match the arm's
    lowest modes; the env arms' never do). Its columns are the clamped link's Ritz modes in
    that span (link 1 loaded as in the ``"clamped"`` basis), mass-normalised and sorted by
    frequency.

    Returns ``(bases, kinds, frequencies_hz)``, one entry a link, as :func:`modal_basis` does.
    Raises ``ValueError`` if a link's mesh has fewer DOFs of a kind than requested.
    """
    n1 = full[0].n
    total = sum(int(v) for c in counts for v in c.values())
    modes = ([np.zeros((n1, 0))], [np.zeros((full[1].n, 0))])
    for joint2_free in (False, True) if total else ():
        off = 1 if joint2_free else 0
        K = scipy.linalg.block_diag(np.zeros((off, off)), full[0].K, full[1].K)
        last = min(off + total, K.shape[0]) - 1
        for theta2 in angles:
            lam, V = scipy.linalg.eigh(K, arm_mass_at_rest(full, theta2, joint2_free),
                                       subset_by_index=(off, last))
            V = V[off:] / np.sqrt(lam)
            modes[0].append(V[:n1])
            modes[1].append(V[n1:])
    # Each link's parts of the modes, ``(n_link, angles and joint conditions, modes)``.
    snapshots = [np.stack(m[1:], axis=1) if len(m) > 1 else m[0][:, None, :] for m in modes]
    m_kept = _coupled_mode_count(full, counts, snapshots)
    parts = [[s[:, :, :m_kept].reshape(s.shape[0], -1)] for s in snapshots]
    masses = (loaded_link1_mass(full), full[1].M_uu)
    bases, kinds, freqs = [], [], []
    for link, body in enumerate(full):
        snaps, M_link = np.hstack(parts[link]), masses[link]
        cols, labels, f_link = [], [], []
        for kind in DEFORMATION_KINDS:
            want = int(counts[link].get(kind, 0))
            if want == 0:
                continue
            idx = _kind_rows(body, kind)
            if idx.size < want:
                raise ValueError(f"link {link + 1}'s mesh has only {idx.size} {kind} DOFs, "
                                 f"{want} modes requested (use a finer mesh or fewer)")
            K_k, M_k = body.K[np.ix_(idx, idx)], M_link[np.ix_(idx, idx)]
            lam_own, own = scipy.linalg.eigh(K_k, M_k)
            own = own / np.sqrt(lam_own)
            S = snaps[idx]
            L = np.linalg.cholesky(K_k)
            spread = np.linalg.norm(L.T @ S)
            S = np.hstack([S, 1e-8 * max(np.abs(S).max(), 1e-300) / np.abs(own).max() * own])
            U, singular = np.linalg.svd(L.T @ S, full_matrices=False)[:2]
            U = U[:, :want]
            # Directions the parts leave empty: the link's lowest clamped modes, in order.
            empty = (singular[:want] <= EMPTY_DIRECTION * spread) | (spread == 0.0)
            if empty.any():
                U = _extend_orthonormal(U[:, ~empty], L.T @ own, int(empty.sum()))
            B = scipy.linalg.solve_triangular(L.T, U, lower=False)
            lam, W = scipy.linalg.eigh(B.T @ K_k @ B, B.T @ M_k @ B)
            B = B @ W
            B = B * np.sign(B[np.abs(B).argmax(axis=0), np.arange(want)])
            col = np.zeros((body.n, want))
            col[idx] = B
            cols.append(col)
            labels += [kind] * want
            f_link.append(np.sqrt(np.clip(lam, 0.0, None)) / (2.0 * np.pi))
        f_all = np.concatenate([np.zeros(0), *f_link])
        order = np.argsort(f_all, kind="stable")
        bases.append(np.hstack([np.zeros((body.n, 0)), *cols])[:, order])
        kinds.append(tuple(labels[i] for i in order))
        freqs.append(f_all[order])
    return tuple(bases), tuple(kinds), tuple(freqs)


def _kind_rows(body, kind: str) -> np.ndarray:
    return np.array([i for i, k in enumerate(body.dof_kinds) if k == kind], dtype=int)


def _extend_orthonormal(Q: np.ndarray, candidates: np.ndarray, n: int) -> np.ndarray:
    """``Q`` (orthonormal columns) with ``n`` more: the first of ``candidates``' columns, in
    order, that are independent of those before (Gram-Schmidt, reorthogonalised)."""
    for z in candidates.T:
        if n == 0:
            break
        r = z - Q @ (Q.T @ z)
        r -= Q @ (Q.T @ r)
        if np.linalg.norm(r) > 1e-8 * np.linalg.norm(z):
            Q, n = np.column_stack([Q, r / np.linalg.norm(r)]), n - 1
    return Q


def _coupled_mode_count(full, counts, snapshots) -> int:
    """The number ``m`` of lowest arm modes the coupled basis spans: the largest, up to the
    snapshots' modes, at which every kept kind of every link leaves at most
    :data:`COUPLED_DISCARD` of its snapshots' strain energy out of its ``counts`` directions."""
    # (link, rows of the kind, its stiffness's Cholesky factor, kept directions) a kept kind.
    kept = []
    for link, body in enumerate(full):
        for kind in DEFORMATION_KINDS:
            want = int(counts[link].get(kind, 0))
            idx = _kind_rows(body, kind)
            if 0 < want < idx.size:
                kept.append((link, idx, np.linalg.cholesky(body.K[np.ix_(idx, idx)]), want))
    for m in range(snapshots[0].shape[2], 0, -1):
        worst = 0.0
        for link, idx, L, want in kept:
            S = snapshots[link][idx, :, :m].reshape(idx.size, -1)
            energy = np.linalg.svd(L.T @ S, compute_uv=False) ** 2
            if energy.sum() > 0.0:
                worst = max(worst, float(energy[want:].sum() / energy.sum()))
        if worst <= COUPLED_DISCARD:
            return m
    return 1


def rest_frequencies(model: FlexArmModel, theta2: float, joint2_free: bool = False
                     ) -> np.ndarray:
    """Natural frequencies [Hz], ascending, of ``model`` at rest at elbow angle ``theta2``.

    The arm is undeformed, without gravity, joint 1 held and joint 2 held or free (its rigid
    mode left out): the generalised eigenproblem of ``K`` and :meth:`FlexArmModel.mass_matrix`
    over those coordinates, i.e. the locked-joint linearisation of the model there.
    """
    keep, K, M = _rest_matrices(model, theta2, joint2_free)
    freqs = _frequencies_hz(K, M)
    return freqs[1:] if joint2_free else freqs


def _rest_matrices(model: FlexArmModel, theta2: float, joint2_free: bool):
    """``(kept coordinates, K, M)`` of the undeformed arm at rest at ``theta2``, joint 1 held
    and joint 2 held or free."""
    q = np.zeros(model.nq)
    q[1] = theta2
    keep = np.arange(1 if joint2_free else 2, model.nq)
    return keep, model.K[np.ix_(keep, keep)], model.mass_matrix(q)[np.ix_(keep, keep)]


def _frequencies_hz(K: np.ndarray, M: np.ndarray) -> np.ndarray:
    """Natural frequencies [Hz], ascending, of the generalised eigenproblem ``K, M``."""
    lam = scipy.linalg.eigh(K, M, eigvals_only=True)
    return np.sqrt(np.clip(lam, 0.0, None)) / (2.0 * np.pi)


#: The two families of deformation that do not mix while the arm lies in its plane: in-plane
#: (axial, in-plane bending and the elbow joint) and out-of-plane (out-of-plane bending and
#: torsion; link 1's twist tilts link 2 out of the plane, so link 2's out-of-plane modes and
#: link 1's torsion are one family).
FAMILIES = {"inplane": ("joint", "axial", "inplane"), "outofplane": ("outplane", "torsion")}


def family_frequencies(model: FlexArmModel, theta2: float, joint2_free: bool = False
                       ) -> dict[str, np.ndarray]:
    """:func:`rest_frequencies` of ``model``, split by :data:`FAMILIES`: ``{family: Hz}``.

    At rest in its plane the arm's ``K`` and ``M`` have no entries between the families (checked
    here: a ``ValueError`` otherwise), so every mode lies in one of them and a basis built of
    shapes of one kind each has a fixed number of frequencies in each, whatever the elbow angle.
    """
    keep, K, M = _rest_matrices(model, theta2, joint2_free)
    kinds = np.array(["joint", "joint", *model.mode_kinds[0], *model.mode_kinds[1]])[keep]
    rows = {f: np.flatnonzero(np.isin(kinds, members)) for f, members in FAMILIES.items()}
    a, b = rows["inplane"], rows["outofplane"]
    for name, X in (("mass", M), ("stiffness", K)):
        cross = np.abs(X[np.ix_(a, b)]).max(initial=0.0)
        if cross > 1e-10 * np.abs(X).max():
            raise ValueError(f"the {name} matrix couples the in-plane and out-of-plane "
                             f"coordinates at theta2 = {theta2} (largest entry {cross:.3g}): "
                             "the arm is not planar at rest")
    out = {}
    for family, idx in rows.items():
        if idx.size == 0:
            out[family] = np.zeros(0)
            continue
        freqs = _frequencies_hz(K[np.ix_(idx, idx)], M[np.ix_(idx, idx)])
        out[family] = freqs[1:] if joint2_free and family == "inplane" else freqs
    return out


def family_split_bound(spectra, n: int, inplane: int) -> float:
    """The least "missing" error (:func:`rest_frequencies`' criterion: the ``n`` reduced
    frequencies against the full model's ``n`` lowest, relative) that any basis with
    ``inplane`` in-plane and ``n - inplane`` out-of-plane shapes can reach, at every one of
    ``spectra`` (:func:`family_frequencies` of the full model, e.g. one per elbow angle and
    joint condition); ``inf`` where a family has fewer modes than asked.

    A Ritz basis's ``k``-th frequency in a family is at least the family's ``k``-th
    (Courant-Fischer), so its ``n`` sorted frequencies are at least the sorted union ``mu`` of
    the ``inplane`` lowest in-plane and ``n - inplane`` lowest out-of-plane ones, and ``mu_k``
    is at least the ``k``-th lowest overall ``lam_k``: the error is at least ``max_k mu_k /
    lam_k - 1``. The bound holds for an elbow-angle-dependent basis too: its counts by family
    cannot change with the angle without a shape that mixes the families."""
    outplane = n - inplane
    worst = 0.0
    for s in spectra:
        fi, fo = s["inplane"], s["outofplane"]
        if inplane > fi.size or outplane > fo.size or min(inplane, outplane) < 0:
            return float("inf")
        mu = np.sort(np.concatenate([fi[:inplane], fo[:outplane]]))
        lam = np.sort(np.concatenate([fi, fo]))[:n]
        if n:
            worst = max(worst, float(np.max(mu / lam - 1.0)))
    return worst
