"""Mapping a state between discretisations of the same arm (``transfer_state``).

References: the deformed links' world points (``link_points``) and the energies of the two
models, which must agree where the target can hold the source's fields exactly (the reduced
basis's own mesh; a mesh that refines the source's elements) and to the interpolation error
otherwise.
"""

from __future__ import annotations

import numpy as np
import pytest

from flexarm_env.config import config_from_dict, config_to_dict
from flexarm_env.dynamics.kinematics import (
    link_points,
    tip_deflections,
    transfer_matrix,
    transfer_state,
)
from flexarm_env.dynamics.model import FlexArmModel
from flexarm_env.envs.settings import load_env_config

#: The FlexArm2BT-v0 arm.
ARM = load_env_config("flexarm2bt_v0")[0]
#: Points along each link at which the deformed shapes are compared.
X = np.linspace(0.0, 1.0, 41)


def random_state(model: FlexArmModel, seed: int = 0) -> np.ndarray:
    """Joint angles and rates of order 1, elastic coordinates of a few millimetres."""
    rng = np.random.default_rng(seed)
    x = np.zeros(model.nx)
    nq = model.nq
    x[:2], x[nq:nq + 2] = rng.uniform(-2.0, 2.0, 2), rng.normal(0.0, 1.0, 2)
    x[2:nq], x[nq + 2:] = rng.normal(0.0, 2e-3, nq - 2), rng.normal(0.0, 2e-2, nq - 2)
    return x


def points(model: FlexArmModel, state: np.ndarray) -> np.ndarray:
    q = state[:model.nq]
    return np.concatenate([link_points(model, q, link, X * model.meshes[link].length)
                           for link in (0, 1)])


def energies(model: FlexArmModel, state: np.ndarray) -> np.ndarray:
    e = model.energies(state)
    return np.array([float(e.kinetic), float(e.elastic)])


@pytest.fixture(scope="module")
def models():
    return {
        "reduced": FlexArmModel(ARM),
        "full5": FlexArmModel(ARM, modes=None, elements_per_link=5),
        "full10": FlexArmModel(ARM, modes=None, elements_per_link=10),
        "full8": FlexArmModel(ARM, modes=None, elements_per_link=8),
    }


def test_reduced_to_its_own_mesh_is_the_basis(models):
    """The reduced coordinates map onto the reduced model's own mesh through its basis."""
    reduced, full = models["reduced"], models["full5"]
    T = transfer_matrix(reduced, full)
    lay, full_lay = reduced.layout, full.layout
    np.testing.assert_allclose(T[full_lay.link1, lay.link1], reduced.bases[0], atol=1e-10)
    np.testing.assert_allclose(T[full_lay.link2, lay.link2], reduced.bases[1], atol=1e-10)
    np.testing.assert_array_equal(T[:2, :2], np.eye(2))


@pytest.mark.parametrize("source, target", [("reduced", "full5"), ("full5", "full10"),
                                            ("reduced", "full10")])
def test_a_field_the_target_holds_is_reproduced(models, source, target):
    """Where the target's space contains the source's fields, the shape (world points to
    1e-12 m) and the elastic energy (1e-12 relative) carry over, and mapping back is exact.
    The kinetic energy agrees to 1e-8: each model integrates the foreshortening's rate over
    its own mesh's Gauss points (measured 4e-9 for 5 -> 10 elements; 2e-15 with the
    geometric stiffening off)."""
    s, t = models[source], models[target]
    x = random_state(s)
    y = transfer_state(s, t, x)
    np.testing.assert_allclose(points(t, y), points(s, x), rtol=0.0, atol=1e-12)
    (kinetic_t, elastic_t), (kinetic_s, elastic_s) = energies(t, y), energies(s, x)
    assert elastic_t == pytest.approx(elastic_s, rel=1e-12)
    assert kinetic_t == pytest.approx(kinetic_s, rel=1e-8)
    np.testing.assert_allclose(transfer_state(t, s, y), x, rtol=0.0, atol=1e-9)


@pytest.mark.parametrize("seed", range(4))
def test_a_field_the_target_cannot_hold_is_interpolated(models, seed):
    """5 elements onto 8 (not nested): a cubic of the coarse mesh is not one of the fine, so
    a smooth shape (the reduced model's modes on the coarse mesh; deflections of centimetres,
    twists of tenths of a radian) is fitted. Measured over these seeds: world points within
    2.6e-4 of the largest elastic displacement, tip deflections within 3.5e-4 and twists
    within 8.1e-4 of their values (the twist is linear on each element, so a kink of the
    coarse field falls inside a fine element); bound 1e-3 for each."""
    s, t = models["full5"], models["full8"]
    x = transfer_state(models["reduced"], s, random_state(models["reduced"], seed=seed))
    y = transfer_state(s, t, x)
    undeformed = x.copy()
    undeformed[2:s.nq] = 0.0
    scale = np.abs(points(s, x) - points(s, undeformed)).max()
    assert np.abs(points(t, y) - points(s, x)).max() < 1e-3 * scale
    got, want = tip_deflections(t, y[:t.nq]), tip_deflections(s, x[:s.nq])
    pairs = zip(got.inplane + got.outplane + got.twist, want.inplane + want.outplane + want.twist,
                strict=True)
    for a, b in pairs:
        # Link 2 out of plane: the reduced basis has none, so both are round-off.
        assert abs(a - b) < 1e-3 * abs(b) or max(abs(a), abs(b)) < 1e-12

def test_bad_input_is_named(models):
    with pytest.raises(ValueError, match="source model's nx"):
        transfer_state(models["reduced"], models["full5"], np.zeros(3))
    data = config_to_dict(ARM)
    data["links"][1]["length"] = 2.0 * data["links"][1]["length"]
    longer = FlexArmModel(config_from_dict(data), modes=None)
    with pytest.raises(ValueError, match="link 2 is .* not the same arm"):
        transfer_matrix(models["reduced"], longer)
