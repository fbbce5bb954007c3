"""Assembly of the two-link frame in the global frame, with joint boundary conditions.

Link 1 runs from the origin along ``R @ X``; link 2 starts at link 1's tip, at angle ``theta2``
about the joint axis ``R @ Z`` (``R`` an optional rotation of the whole structure, identity by
default). Every node carries the global DOFs of its element kind (space: three translations and
three rotations; plane: X, Y translations and the rotation about Z). Joint 2 is two coincident
nodes, the tip of link 1 and the root of link 2.

Boundary conditions are algebra on the assembled matrices, as in scikit-fem's ``condense``: the
unconstrained global matrices ``K_f, M_f`` are reduced to ``K = T.T @ K_f @ T`` and
``M = T.T @ M_f @ T`` by a constraint map ``T`` (full DOFs ``= T @`` reduced DOFs). ``T`` has one
column a retained DOF, expressed in link-local directions: where those are global axes (no
rotation ``R``, ``theta2 = 0``), ``T`` is the 0/1 selection of ``condense`` plus the sharing of
the joint-2 DOFs. The conditions it encodes:

* joint 1 ``"clamped"`` (all base DOFs fixed) or ``"pinned"`` (base rotation about the joint
  axis free);
* joint 2 ``"rigid"`` (link 2's root shares all DOFs of link 1's tip) or ``"pinned"`` (a hinge:
  shares the translations and rotations, plus a relative rotation about the joint axis);
* without axial DOFs each link is inextensible: every node's displacement along the link equals
  that of the link's root (zero for link 1, the joint's for link 2).

Hub 1's inertia is lumped at the base node, hub 2's mass and inertia at link 2's root node and
the payload's at link 2's tip node; their inertias are given about the local axes of the link
they ride on.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flexarm_env.fem import elements as el
from flexarm_env.fem.link import DEFORMATION_KINDS, KIND_OF_DOF, _frozen, check_mesh_size

__all__ = ["JOINT1", "JOINT2", "ArmAssembly", "assemble_arm"]

JOINT1 = ("clamped", "pinned")
JOINT2 = ("rigid", "pinned")


@dataclass(frozen=True, eq=False)
class ArmAssembly:
    """The assembled two-link frame: global matrices, constraint map and element data.

    Attributes
    ----------
    element, elements_per_link, axial, theta2, joint1, joint2
        The model choices (``theta2`` in radians).
    rotation : ndarray (3, 3)
        Rotation applied to the whole structure (identity for the arm as the paper draws it).
    node_positions : ndarray (2n + 2, 3)
        Global node coordinates: link 1 nodes ``0..n``, link 2 nodes ``n+1..2n+1``.
    full_stiffness, full_mass : ndarray (nfull, nfull)
        Unconstrained global matrices (lumped bodies included in the mass).
    constraint : ndarray (nfull, n)
        ``T``: full global DOFs from the retained ones.
    stiffness, mass : ndarray (n, n)
        ``T.T @ K_f @ T`` and ``T.T @ M_f @ T``.
    dof_labels : tuple of (int, int, str)
        ``(link, node in link, kind)`` of each retained DOF, kind in ``u, v, w, tx, ty, tz``
        along that link's local axes.
    element_dofs : ndarray (ne, 2 * dofs_per_node)
        Full DOF indices of each element.
    element_transforms, element_stiffness, element_mass : ndarray (ne, k, k)
        Local-from-global transformation and local matrices of each element.
    element_link : ndarray (ne,)
        Link (1 or 2) of each element.
    """

    element: str
    elements_per_link: int
    axial: bool
    theta2: float
    joint1: str
    joint2: str
    rotation: NDArray[np.float64]
    node_positions: NDArray[np.float64]
    full_stiffness: NDArray[np.float64]
    full_mass: NDArray[np.float64]
    constraint: NDArray[np.float64]
    stiffness: NDArray[np.float64]
    mass: NDArray[np.float64]
    dof_labels: tuple[tuple[int, int, str], ...]
    element_dofs: NDArray[np.intp]
    element_transforms: NDArray[np.float64]
    element_stiffness: NDArray[np.float64]
    element_mass: NDArray[np.float64]
    element_link: NDArray[np.intp]

    @property
    def ndof(self) -> int:
        return self.constraint.shape[1]

    @property
    def dofs_per_node(self) -> int:
        return len(el.ELEMENTS[self.element])

    def expand(self, q: ArrayLike) -> NDArray[np.float64]:
        """Full global DOFs ``T @ q`` of retained DOF vectors ``q`` (n,) or (n, m)."""
        return self.constraint @ np.asarray(q, dtype=float)

    def energy_by_kind(self, q: ArrayLike, which: str = "strain") -> NDArray[np.float64]:
        """Element energies of retained DOF vectors, split by deformation kind.

        Returns an array (m, 4) of ``1/2 d^T k d`` (``which="strain"``) or ``1/2 d^T m d``
        (``"kinetic"``, distributed mass only, per unit squared frequency) summed over the
        elements, with ``d`` in each element's local frame, for the kinds
        :data:`~flexarm_env.fem.link.DEFORMATION_KINDS`. Local element matrices are
        block-diagonal by kind, so the four columns add up to the total.
        """
        if which not in ("strain", "kinetic"):
            raise ValueError(f"which must be 'strain' or 'kinetic', got {which!r}")
        full = self.expand(np.asarray(q, dtype=float).reshape(self.ndof, -1))
        d = np.einsum("eij,ejm->eim", self.element_transforms, full[self.element_dofs])
        mat = self.element_stiffness if which == "strain" else self.element_mass
        kd = np.einsum("eij,ejm->eim", mat, d)
        per_dof = 0.5 * np.einsum("eim,eim->im", d, kd)  # (2*dpn, m)
        names = el.ELEMENTS[self.element] * 2
        out = np.zeros((full.shape[1], len(DEFORMATION_KINDS)))
        for i, name in enumerate(names):
            out[:, DEFORMATION_KINDS.index(KIND_OF_DOF[name])] += per_dof[i]
        return out


def _check_rotation(rotation: ArrayLike | None, element: str) -> NDArray[np.float64]:
    if rotation is None:
        return np.eye(3)
    r = np.asarray(rotation, dtype=float)
    if r.shape != (3, 3) or not np.allclose(r.T @ r, np.eye(3), atol=1e-10):
        raise ValueError("rotation must be a 3x3 orthogonal matrix")
    if np.linalg.det(r) < 0:
        raise ValueError("rotation must be proper (det = +1)")
    if element == "plane" and not np.allclose(r[:, 2], [0.0, 0.0, 1.0], atol=1e-10):
        raise ValueError("a plane-frame model can only be rotated about Z")
    return r


def _body(body: Any) -> tuple[float, NDArray[np.float64]]:
    if body is None:
        return 0.0, np.zeros(3)
    return float(body.mass), np.asarray(body.inertia, dtype=float).reshape(3)


def _translations(node: int, nt: int, dpn: int) -> slice:
    """Full DOF indices of a node's ``nt`` translations."""
    return slice(node * dpn, node * dpn + nt)


def _rotations(node: int, nt: int, dpn: int) -> slice:
    """Full DOF indices of a node's rotations."""
    return slice(node * dpn + nt, node * dpn + dpn)


def _assemble_elements(cfg: Any, n: int, space: bool, transforms: list, dpn: int, nfull: int):
    """The unconstrained global stiffness and mass of both links' ``n`` elements each, and the
    per-element lists (DOFs, transformation, local stiffness and mass, link)."""
    lengths = tuple(float(link.length) for link in cfg.links)
    k_full = np.zeros((nfull, nfull))
    m_full = np.zeros((nfull, nfull))
    e_dofs, e_t, e_k, e_m, e_link = [], [], [], [], []
    for li, link in enumerate(cfg.links):
        sec = link.section
        h = lengths[li] / n
        if space:
            k_loc = el.space_frame_stiffness(link.E, link.G, sec.area, sec.Iy, sec.Iz, sec.J, h)
            m_loc = el.space_frame_mass(link.rho, sec.area, sec.Ip, h)
        else:
            k_loc = el.plane_frame_stiffness(link.E, sec.area, sec.Iz, h)
            m_loc = el.plane_frame_mass(link.rho, sec.area, h)
        t = transforms[li]
        kg, mg = t.T @ k_loc @ t, t.T @ m_loc @ t
        for e in range(n):
            a = li * (n + 1) + e
            dofs = np.r_[a * dpn : a * dpn + 2 * dpn]
            k_full[np.ix_(dofs, dofs)] += kg
            m_full[np.ix_(dofs, dofs)] += mg
            e_dofs.append(dofs)
            e_t.append(t)
            e_k.append(k_loc)
            e_m.append(m_loc)
            e_link.append(li + 1)
    return k_full, m_full, (e_dofs, e_t, e_k, e_m, e_link)


def _add_bodies(m_full: NDArray[np.float64], cfg: Any, n: int, space: bool, nt: int, dpn: int,
                lams: list) -> None:
    """Lump hub 1, hub 2 and the payload into ``m_full`` at their nodes, their inertias about
    the local axes of the link they ride on."""
    hubs = tuple(getattr(cfg, "hubs", None) or (None, None))
    bodies = ((hubs[0], 0, 0), (hubs[1], n + 1, 1), (getattr(cfg, "payload", None), 2 * n + 1, 1))
    for body, node, li in bodies:
        mass, inertia = _body(body)
        tr, rt = _translations(node, nt, dpn), _rotations(node, nt, dpn)
        m_full[tr, tr] += mass * np.eye(nt)
        if space:
            m_full[rt, rt] += lams[li].T @ np.diag(inertia) @ lams[li]
        else:
            m_full[rt, rt] += inertia[2]


def _constraint_map(n: int, axial: bool, joint1: str, joint2: str, nfull: int, nt: int,
                    dpn: int, trans_names: tuple[str, ...], trans_axes: list,
                    rot_names: tuple[str, ...], rot_axes: list, joint_axis: NDArray[np.float64]
                    ) -> tuple[NDArray[np.float64], list[tuple[int, int, str]]]:
    """The constraint map ``T`` (one column a retained DOF) and the retained DOFs' labels."""
    cols: list[NDArray[np.float64]] = []
    labels: list[tuple[int, int, str]] = []

    def tr(node: int) -> slice:
        return _translations(node, nt, dpn)

    def rt(node: int) -> slice:
        return _rotations(node, nt, dpn)

    def new(label: tuple[int, int, str]) -> NDArray[np.float64]:
        c = np.zeros(nfull)
        cols.append(c)
        labels.append(label)
        return c

    def link_nodes(li: int, first: int) -> None:
        for j in range(1, n + 1):
            node = first + j
            for k, name in enumerate(trans_names):
                if name == "u" and not axial:
                    continue
                new((li + 1, j, name))[tr(node)] = trans_axes[li][k]
            for k, name in enumerate(rot_names):
                new((li + 1, j, name))[rt(node)] = rot_axes[li][k]

    if joint1 == "pinned":
        new((1, 0, "tz"))[rt(0)] = joint_axis
    link_nodes(0, 0)
    for c in cols:  # link 2's root moves with link 1's tip ...
        c[tr(n + 1)] = c[tr(n)]
        c[rt(n + 1)] = c[rt(n)]
    if joint2 == "pinned":  # ... plus a relative rotation about the hinge axis
        new((2, 0, "tz"))[rt(n + 1)] = joint_axis
    if not axial:  # inextensible link 2: axial displacement of its root at every node
        e2 = trans_axes[1][0]
        for c in cols:
            along = e2 * (e2 @ c[tr(n + 1)])
            for j in range(1, n + 1):
                c[tr(n + 1 + j)] += along
    link_nodes(1, n + 1)
    return np.column_stack(cols), labels


def assemble_arm(
    cfg: Any,
    theta2: float = 0.0,
    joint1: str = "clamped",
    joint2: str = "rigid",
    *,
    element: str | None = None,
    elements_per_link: int | None = None,
    axial: bool | None = None,
    rotation: ArrayLike | None = None,
) -> ArmAssembly:
    """Assemble the two-link frame of an :class:`~flexarm_env.config.ArmConfig`.

    Parameters
    ----------
    cfg
        The arm: ``links``, ``hubs``, ``payload`` and ``discretization`` are used.
    theta2
        Joint-2 angle in radians (link 2 relative to link 1, about the joint axis).
    joint1, joint2
        ``"clamped"``/``"pinned"`` and ``"rigid"``/``"pinned"`` (see the module docstring).
    element, elements_per_link, axial
        Override the config's discretization.
    rotation
        Rotate the whole structure (3x3 proper rotation; about Z only for plane elements).

    Returns
    -------
    ArmAssembly
    """
    disc = cfg.discretization
    element = disc.element if element is None else element
    n = int(disc.elements_per_link if elements_per_link is None else elements_per_link)
    axial = bool(disc.axial if axial is None else axial)
    if element not in el.ELEMENTS:
        raise ValueError(f"element must be 'plane' or 'space', got {element!r}")
    if joint1 not in JOINT1:
        raise ValueError(f"joint1 must be one of {JOINT1}, got {joint1!r}")
    if joint2 not in JOINT2:
        raise ValueError(f"joint2 must be one of {JOINT2}, got {joint2!r}")
    if n < 1:
        raise ValueError(f"elements_per_link must be >= 1, got {n}")
    check_mesh_size(element, n, links=2)
    r = _check_rotation(rotation, element)
    space = element == "space"
    dpn = 6 if space else 3
    nt = 3 if space else 2  # translation components a node
    axis = r[:, 2]
    c2, s2 = np.cos(theta2), np.sin(theta2)
    dirs = (r[:, 0], r @ np.array([c2, s2, 0.0]))
    lengths = tuple(float(link.length) for link in cfg.links)

    # Geometry: link 1 nodes 0..n, link 2 nodes n+1..2n+1 (node n+1 coincides with node n).
    s = np.linspace(0.0, 1.0, n + 1)[:, None]
    p1 = s * lengths[0] * dirs[0]
    p2 = p1[-1] + s * lengths[1] * dirs[1]
    pos = np.vstack([p1, p2])
    nnodes = 2 * n + 2
    nfull = nnodes * dpn

    # Local axes of each link: rows (x, y, z) in global components; in the plane, 2-D rows.
    lams = [el.direction_cosines(np.zeros(3), d, z_ref=axis) for d in dirs]
    if space:
        trans_axes = lams
        rot_axes = lams
        transforms = [el.transformation_matrix(lam) for lam in lams]
        rot_names: tuple[str, ...] = ("tx", "ty", "tz")
        joint_axis = axis
    else:
        trans_axes = [el.plane_direction_cosines((0.0, 0.0), d[:2]) for d in dirs]
        rot_axes = [np.ones((1, 1))] * 2
        transforms = [el.plane_transformation_matrix(lam) for lam in trans_axes]
        rot_names = ("tz",)
        joint_axis = np.ones(1)
    trans_names = ("u", "v", "w")[:nt]

    k_full, m_full, elements = _assemble_elements(cfg, n, space, transforms, dpn, nfull)
    _add_bodies(m_full, cfg, n, space, nt, dpn, lams)
    t_map, labels = _constraint_map(n, axial, joint1, joint2, nfull, nt, dpn, trans_names,
                                    trans_axes, rot_names, rot_axes, joint_axis)
    e_dofs, e_t, e_k, e_m, e_link = elements

    return ArmAssembly(
        element=element,
        elements_per_link=n,
        axial=axial,
        theta2=float(theta2),
        joint1=joint1,
        joint2=joint2,
        rotation=_frozen(r),
        node_positions=_frozen(pos),
        full_stiffness=_frozen(k_full),
        full_mass=_frozen(m_full),
        constraint=_frozen(t_map),
        stiffness=_frozen(t_map.T @ k_full @ t_map),
        mass=_frozen(t_map.T @ m_full @ t_map),
        dof_labels=tuple(labels),
        element_dofs=_frozen(np.array(e_dofs, dtype=np.intp)),
        element_transforms=_frozen(np.array(e_t)),
        element_stiffness=_frozen(np.array(e_k)),
        element_mass=_frozen(np.array(e_m)),
        element_link=_frozen(np.array(e_link, dtype=np.intp)),
    )
