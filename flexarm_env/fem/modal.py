"""Modal analysis: the generalised eigenproblem ``K phi = omega^2 M phi`` and mode labels.

Each mode is labelled by the deformation kind that holds the largest share of its strain energy
(computed element by element in the local frames, where the element matrices are block-diagonal
by kind): ``"inplane bending"``, ``"outplane bending"``, ``"torsion"`` or ``"axial"``. Modes
with no strain energy (numerically zero frequency) are ``"rigid"``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from flexarm_env.fem.assembly import ArmAssembly, assemble_arm
from flexarm_env.fem.link import DEFORMATION_KINDS

__all__ = ["JOINTS", "LABELS", "RIGID", "ModalResult", "arm_modes", "solve_modes"]

#: Label of each deformation kind.
LABELS: dict[str, str] = {
    "axial": "axial",
    "inplane": "inplane bending",
    "outplane": "outplane bending",
    "torsion": "torsion",
}
RIGID = "rigid"

#: Joint conditions of :func:`arm_modes`: (joint 1, joint 2).
JOINTS: dict[str, tuple[str, str]] = {
    "locked": ("clamped", "rigid"),
    "pinned": ("pinned", "pinned"),
    "free": ("clamped", "pinned"),
}

#: Default rigid-mode threshold of :func:`solve_modes` on ``omega^2``, relative to
#: ``max(diag(K) / diag(M))`` (an estimate of the largest eigenvalue). On the arms of
#: ``configs/`` (1-20 elements a link, with and without axial DOFs) round-off leaves zero modes
#: below 6e-14 of it and the lowest elastic mode lies above 4e-9 of it.
RIGID_TOL = 1e-11

#: Rigid modes of each joint condition: the base rotation and/or the joint-2 hinge rotation.
_RIGID_COUNT = {"locked": 0, "pinned": 2, "free": 1}


@dataclass(frozen=True, eq=False)
class ModalResult:
    """Natural frequencies and mass-normalised mode shapes, ascending.

    Attributes
    ----------
    frequencies_hz : ndarray (m,)
        Natural frequencies in Hz (zero for rigid modes).
    shapes : ndarray (n, m)
        Mode shapes as columns in the DOFs of ``K`` and ``M``, with ``shapes.T @ M @ shapes = I``
        and the largest-magnitude entry of each column positive.
    labels : tuple of str
        Dominant kind of each mode (see :data:`LABELS`) or ``"rigid"``.
    eigenvalues : ndarray (m,)
        ``omega^2`` in rad^2/s^2 as computed (rigid modes may be tiny negative numbers).
    energy_shares : ndarray (m, 4) or None
        Share of each mode's strain energy (kinetic for rigid modes) by kind, columns
        ``("axial", "inplane", "outplane", "torsion")``; None when no kinds were given.
    assembly : ArmAssembly or None
        The assembled arm, for results of :func:`arm_modes`.
    joints : str or None
        ``"locked"``, ``"pinned"`` or ``"free"`` for results of :func:`arm_modes`.
    """

    frequencies_hz: NDArray[np.float64]
    shapes: NDArray[np.float64]
    labels: tuple[str, ...]
    eigenvalues: NDArray[np.float64]
    energy_shares: NDArray[np.float64] | None = None
    assembly: ArmAssembly | None = None
    joints: str | None = None

    @property
    def omegas(self) -> NDArray[np.float64]:
        """Natural circular frequencies in rad/s."""
        return 2.0 * np.pi * self.frequencies_hz

    @property
    def rigid(self) -> NDArray[np.bool_]:
        """True for rigid (zero-frequency) modes."""
        return np.array([lab == RIGID for lab in self.labels], dtype=bool)

    def __len__(self) -> int:
        return len(self.frequencies_hz)


def _validate(K: ArrayLike, M: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    k = np.asarray(K, dtype=float)
    m = np.asarray(M, dtype=float)
    if k.ndim != 2 or k.shape[0] != k.shape[1] or k.shape != m.shape:
        raise ValueError(f"K and M must be square and of one shape, got {k.shape}, {m.shape}")
    for name, a in (("K", k), ("M", m)):
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name} has non-finite entries")
        if not np.allclose(a, a.T, rtol=0.0, atol=1e-10 * max(abs(a).max(), 1e-300)):
            raise ValueError(f"{name} is not symmetric")
    return k, m


def _eigh(
    k: NDArray[np.float64], m: NDArray[np.float64], count: int | None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    n = k.shape[0]
    if count is not None:
        if int(count) != count or count < 1:
            raise ValueError(f"count must be an integer >= 1, got {count!r}")
        count = min(int(count), n)
    subset = None if count is None or count == n else (0, count - 1)
    try:
        lam, phi = scipy.linalg.eigh(k, m, subset_by_index=subset)
    except np.linalg.LinAlgError as exc:
        raise ValueError(f"mass matrix is not positive definite ({exc})") from exc
    # Deterministic signs: largest-magnitude entry of each mode positive.
    big = np.abs(phi).argmax(axis=0)
    phi = phi * np.sign(phi[big, np.arange(phi.shape[1])])
    return lam, phi


def _finish(
    lam: NDArray[np.float64],
    phi: NDArray[np.float64],
    rigid: NDArray[np.bool_],
    shares: NDArray[np.float64] | None,
    **extra: Any,
) -> ModalResult:
    freqs = np.sqrt(np.clip(lam, 0.0, None)) / (2.0 * np.pi)
    freqs[rigid] = 0.0
    if shares is None:
        labels = tuple(RIGID if r else "elastic" for r in rigid)
    else:
        labels = tuple(
            RIGID if r else LABELS[DEFORMATION_KINDS[int(np.argmax(s))]]
            for r, s in zip(rigid, shares, strict=True)
        )
    return ModalResult(
        frequencies_hz=freqs,
        shapes=phi,
        labels=labels,
        eigenvalues=lam,
        energy_shares=shares,
        **extra,
    )


def _normalise(
    strain: NDArray[np.float64], kinetic: NDArray[np.float64], rigid: NDArray[np.bool_]
) -> NDArray[np.float64]:
    e = np.where(rigid[:, None], kinetic, strain)
    total = e.sum(axis=1, keepdims=True)
    return np.divide(e, total, out=np.zeros_like(e), where=total > 0)


def solve_modes(
    K: ArrayLike,
    M: ArrayLike,
    count: int | None = None,
    dof_kinds: Sequence[str] | None = None,
    rigid_tol: float = RIGID_TOL,
) -> ModalResult:
    """Solve ``K phi = omega^2 M phi`` (``scipy.linalg.eigh``) for the lowest ``count`` modes.

    Parameters
    ----------
    K, M
        Symmetric stiffness (positive semi-definite) and mass (positive definite), (n, n).
    count
        Number of lowest modes (all when None).
    dof_kinds
        Deformation kind of each DOF (``"axial"``, ``"inplane"``, ``"outplane"``,
        ``"torsion"``), e.g. :attr:`LinkMesh.dof_kinds`; K and M must then be block-diagonal
        by kind (true in a link's own frame). Without it labels are ``"elastic"``/``"rigid"``.
    rigid_tol
        A mode is rigid when ``omega^2 <= rigid_tol * max(diag(K) / diag(M))``.

    Returns
    -------
    ModalResult
    """
    k, m = _validate(K, M)
    lam, phi = _eigh(k, m, count)
    rigid = lam <= rigid_tol * float(np.max(np.diag(k) / np.diag(m)))
    shares = None
    if dof_kinds is not None:
        kinds = list(dof_kinds)
        if len(kinds) != k.shape[0]:
            raise ValueError(f"dof_kinds has {len(kinds)} entries for {k.shape[0]} DOFs")
        strain = np.zeros((phi.shape[1], len(DEFORMATION_KINDS)))
        kinetic = np.zeros_like(strain)
        kphi, mphi = k @ phi, m @ phi
        for j, kind in enumerate(DEFORMATION_KINDS):
            sel = np.array([x == kind for x in kinds], dtype=bool)
            strain[:, j] = 0.5 * np.einsum("im,im->m", phi[sel], kphi[sel])
            kinetic[:, j] = 0.5 * np.einsum("im,im->m", phi[sel], mphi[sel])
        shares = _normalise(strain, kinetic, rigid)
    return _finish(lam, phi, rigid, shares)


def arm_modes(
    cfg: Any,
    joints: str = "locked",
    theta2: float = 0.0,
    elements_per_link: int | None = None,
    count: int | None = None,
    *,
    element: str | None = None,
    axial: bool | None = None,
    rotation: ArrayLike | None = None,
) -> ModalResult:
    """Natural modes of the two-link arm of ``cfg`` linearised at joint angle ``theta2`` (rad).

    ``joints``: ``"locked"`` (base clamped, joint 2 rigid), ``"pinned"`` (both joints free
    about Z: two rigid modes) or ``"free"`` (base clamped, joint 2 pinned: one rigid mode).
    ``elements_per_link``, ``element`` and ``axial`` override the config's discretization;
    ``rotation`` rotates the whole structure (see :func:`assemble_arm`).
    """
    if joints not in JOINTS:
        raise ValueError(f"joints must be one of {tuple(JOINTS)}, got {joints!r}")
    j1, j2 = JOINTS[joints]
    asm = assemble_arm(
        cfg,
        theta2,
        j1,
        j2,
        element=element,
        elements_per_link=elements_per_link,
        axial=axial,
        rotation=rotation,
    )
    lam, phi = _eigh(asm.stiffness, asm.mass, count)
    # The mechanisms are known exactly (K's null space is the free joint rotations), so the
    # lowest _RIGID_COUNT modes are rigid whatever the round-off.
    rigid = np.arange(lam.size) < _RIGID_COUNT[joints]
    shares = _normalise(
        asm.energy_by_kind(phi, "strain"), asm.energy_by_kind(phi, "kinetic"), rigid
    )
    return _finish(lam, phi, rigid, shares, assembly=asm, joints=joints)
