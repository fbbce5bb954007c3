"""Size limits checked before the finite-element and full-model paths allocate.

A mesh of ``n`` elements a link gives dense matrices of order ``n`` (every FE and modal
routine), the full FE model's linearisation (complex step over a batch of ``nx`` states, each
with its own ``nq x nq`` mass matrix) grows as ``nq**3``, and a run's outputs as its number of
samples. Rather than fail deep inside
numpy with an ``ArrayMemoryError``, the callers estimate those sizes from the discretization
and refuse anything above :data:`MAX_ARRAY_BYTES` with a one-line error naming the limit.

This module is a leaf: it imports nothing from the package, so the configuration, the FE
code, the dynamics and the commands can all use it.
"""

from __future__ import annotations

__all__ = [
    "MAX_ARRAY_BYTES",
    "MAX_SUBSTEPS",
    "fe_bytes",
    "format_bytes",
    "free_dofs_per_link",
    "full_model_coordinates",
    "linearisation_bytes",
    "node_dofs",
    "over_limit",
    "trajectory_bytes",
]

#: Most memory [bytes] that one dense FE matrix set (stiffness, mass, eigenvectors and the
#: eigensolver's workspace) or one full-model linearisation may take: 4 GiB. A space-frame
#: mesh reaches it at 642 elements a link for the modal analysis and, without axial DOFs,
#: at 29 for the full model's linearisation.
MAX_ARRAY_BYTES = 4 * 2**30

#: Most fixed-step substeps a control period may take (the default arm needs 4 RK8 steps for
#: 10 ms; a control period that needs more is refused rather than left to run for hours).
MAX_SUBSTEPS = 100_000

#: Dense ``N x N`` float arrays that a modal analysis holds at once (stiffness, mass,
#: eigenvectors, the eigensolver's copies and workspace; measured with tracemalloc).
_FE_MATRICES = 9

#: Complex ``nq x nq`` arrays a state of the full model's complex-step batch holds at once
#: (the mass matrix, its factor and the body terms; measured with tracemalloc).
_LINEARISATION_MATRICES = 5


def node_dofs(element: str, axial: bool) -> int:
    """Elastic DOFs a node keeps: space frame 6 (5 without axial), plane frame 3 (2)."""
    per_node = 6 if element == "space" else 3
    return per_node if axial else per_node - 1


def free_dofs_per_link(element: str, elements: int, axial: bool) -> int:
    """Elastic DOFs of one link clamped at its root (``elements`` free nodes)."""
    return int(elements) * node_dofs(element, axial)


def fe_bytes(element: str, elements: int, links: int = 2) -> int:
    """Memory [bytes] of a modal analysis of ``links`` meshed links of ``elements`` elements
    each, all nodal DOFs kept (the largest dense FE system any path assembles)."""
    per_node = 6 if element == "space" else 3
    order = links * (int(elements) + 1) * per_node
    return _FE_MATRICES * 8 * order * order


def full_model_coordinates(element: str, elements: int, axial: bool) -> int:
    """``nq`` of the full FE model (no modal reduction): two joint angles and both links'
    elastic DOFs."""
    return 2 + 2 * free_dofs_per_link(element, elements, axial)


def linearisation_bytes(nq: int) -> int:
    """Memory [bytes] of one complex-step linearisation of a model with ``nq`` coordinates:
    ``2 nq + 2`` complex states, each with ``nq x nq`` matrices."""
    nq = int(nq)
    return _LINEARISATION_MATRICES * 16 * (2 * nq + 2) * nq * nq


def trajectory_bytes(samples: float, nx: int) -> float:
    """Memory [bytes] of a run's ``samples`` output samples: the states (``nx`` and the two
    energy integrals), a copy of them and the output table's columns (at most 64 a sample)."""
    return 8.0 * float(samples) * (2 * (int(nx) + 2) + 64)


def batch_bytes(num_envs: int, nq: int) -> int:
    """Memory [bytes] of a batched env's per-arm arrays (states, RK4 stages, measurements,
    observations, infos) for `num_envs` arms of `nq` coordinates: ``8 (24 nq + nq^2 + 64)``
    an arm. Calibrated with tracemalloc on the default arm (nq = 10) over a reset and two
    steps: 2.1-2.4 KiB an arm measured at 2000-8000 arms, 3.2 KiB estimated."""
    return 8 * int(num_envs) * (24 * int(nq) + int(nq) ** 2 + 64)


def format_bytes(nbytes: float) -> str:
    """``2.62 TiB``-style text of a byte count (binary prefixes)."""
    value = float(nbytes)
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if value < 1024.0 or unit == "PiB":
            return f"{value:.3g} {unit}"
        value /= 1024.0
    raise AssertionError("unreachable")  # pragma: no cover


def over_limit(nbytes: int, what: str) -> str | None:
    """None if ``nbytes`` is within :data:`MAX_ARRAY_BYTES`, else the reason, phrased to
    follow a key or option name (``"... needs 2.62 TiB, above the limit of 1 GiB ..."``)."""
    if nbytes <= MAX_ARRAY_BYTES:
        return None
    return (f"is too large: {what} would need {format_bytes(nbytes)}, above the limit of "
            f"{format_bytes(MAX_ARRAY_BYTES)} (flexarm_env.limits.MAX_ARRAY_BYTES)")
