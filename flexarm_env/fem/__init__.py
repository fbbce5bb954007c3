"""Finite elements of the flexible links: element matrices, meshing, assembly, modal analysis.

* :mod:`~flexarm_env.fem.elements`: plane-frame (6x6) and space-frame (12x12) Euler-Bernoulli
  elements, consistent loads, direction cosines and shape functions.
* :mod:`~flexarm_env.fem.link`: one link meshed in its own frame (:class:`LinkMesh`).
* :mod:`~flexarm_env.fem.assembly`: the two-link frame in the global frame with joint conditions.
* :mod:`~flexarm_env.fem.modal`: frequencies, mass-normalised mode shapes and mode labels.
"""

from flexarm_env.fem.assembly import ArmAssembly, assemble_arm
from flexarm_env.fem.link import DEFORMATION_KINDS, LinkMesh, mesh_link
from flexarm_env.fem.modal import ModalResult, arm_modes, solve_modes

__all__ = [
    "DEFORMATION_KINDS",
    "ArmAssembly",
    "LinkMesh",
    "ModalResult",
    "arm_modes",
    "assemble_arm",
    "mesh_link",
    "solve_modes",
]
