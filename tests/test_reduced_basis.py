"""The reduced bases against the full FE model, swept over elbow angles.

At rest, undeformed, joint 1 held and joint 2 held ("locked") or free ("pinned"), the reduced
model's natural frequencies (its ``K`` and ``M(q)``, :func:`rest_frequencies`) are compared with
the full FE model's of the same mesh and of a finer one (:func:`arm_modes`, 8 elements a link).
The criterion: every reduced frequency within 2 % of a full-model frequency (no spurious mode)
and the reduced model's ``n`` frequencies within 2 % of the full model's ``n`` lowest (no
missing mode below its highest kept one). ``docs/model_reduction.md`` has the sweep tables.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest
import yaml

from flexarm_env.config import config_from_dict
from flexarm_env.dynamics import kernel
from flexarm_env.dynamics.model import FlexArmModel
from flexarm_env.dynamics.reduction import (
    BASES,
    arm_mass_at_rest,
    family_frequencies,
    family_split_bound,
    rest_frequencies,
)
from flexarm_env.fem.modal import arm_modes

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
ARMS = ("flexarm2bt_v0", "flexarm2b_v0", "paper_table3_consistent")
THETA2 = np.linspace(-2.5, 2.5, 11)
FINE = 8
TOL = 0.02

#: Modes kept by link (link 1, link 2) of the space arms: link 2 keeps a third in-plane mode
#: instead of its out-of-plane one (the counts the sweep favours; ``docs/model_reduction.md``).
#: The env arms' are their configs' (a test checks it); Table 3's config is the full model.
SPACE = ({"inplane": 2, "outplane": 1, "torsion": 1}, {"inplane": 3, "torsion": 1})
COUNTS = {"flexarm2bt_v0": SPACE, "flexarm2b_v0": ({"inplane": 2}, {"inplane": 2}),
          "paper_table3_consistent": SPACE}

#: Cases measured to fail the criterion (worst spurious / missing error over the sweep, either
#: mesh). The space arms fail worst at theta2 = 0: link 1's torsion with link 2 straight is a
#: real 140 Hz (2BT) or 240 Hz (Table 3) mode with full-model modes below it that the basis
#: lacks; at the other angles the coupled basis misses by up to 3.2 % and 8.1 %. At 8
#: coordinates no basis of either space arm can pass, by its family counts alone
#: (:func:`test_no_basis_of_these_sizes_can_meet_the_criterion`). The 2B arm:
#: two in-plane shapes on link 1 do not serve joint 2 held and free at once; no fixed basis of
#: its size does (the best found by optimising every entry of both links' bases: 3.0 %,
#: ``benchmarks/basis_optimum.py``), nor one optimised at a single elbow angle (2.8-3.0 %).
FAILS = {
    ("flexarm2bt_v0", "locked", "coupled"): "5.1 % / 43 %",
    ("flexarm2bt_v0", "pinned", "coupled"): "5.1 % / 9.8 %",
    ("flexarm2bt_v0", "locked", "clamped"): "3.0 % / 43 %",
    ("flexarm2bt_v0", "pinned", "clamped"): "3.3 % / 23 %",
    ("flexarm2b_v0", "locked", "coupled"): "2.4 % / 2.4 %",
    ("flexarm2b_v0", "pinned", "coupled"): "3.9 % / 4.0 %",
    ("flexarm2b_v0", "pinned", "clamped"): "2.2 % / 26 %",
    ("paper_table3_consistent", "locked", "coupled"): "6.7 % / 75 %",
    ("paper_table3_consistent", "pinned", "coupled"): "9.7 % / 33 %",
    ("paper_table3_consistent", "locked", "clamped"): "16 % / 69 %",
    ("paper_table3_consistent", "pinned", "clamped"): "15 % / 67 %",
}


@functools.cache
def arm(name: str):
    data = yaml.safe_load((CONFIGS / f"{name}.yaml").read_text())
    data.pop("env", None)
    return config_from_dict(data)


@pytest.mark.parametrize("name", ["flexarm2bt_v0", "flexarm2b_v0"])
def test_the_swept_counts_and_basis_of_the_env_arms_are_their_configs(name):
    disc = arm(name).discretization
    modes = disc.modes if isinstance(disc.modes, tuple) else (disc.modes,) * 2
    for link, counts in enumerate(COUNTS[name]):
        assert {k: getattr(modes[link], k) for k in counts} == counts
        assert sum(vars(modes[link]).values()) == sum(counts.values())
    assert disc.basis == "coupled"


@functools.cache
def full_model(name: str) -> FlexArmModel:
    return FlexArmModel(arm(name), modes=None)


@functools.cache
def reduced_model(name: str, basis: str) -> FlexArmModel:
    return FlexArmModel(arm(name), modes=COUNTS[name], basis=basis)


@functools.cache
def full_frequencies(name: str, theta2: float, joints: str) -> np.ndarray:
    """The full model's frequencies at rest (:func:`rest_frequencies`) [Hz]."""
    return rest_frequencies(full_model(name), theta2, joints == "pinned")


@functools.cache
def fine_frequencies(name: str, theta2: float, joints: str, count: int) -> np.ndarray:
    """The lowest ``count`` elastic frequencies of the finer mesh's FE arm [Hz]."""
    res = arm_modes(arm(name), "free" if joints == "pinned" else "locked", theta2,
                    elements_per_link=FINE, count=count + 1)
    return res.frequencies_hz[~res.rigid][:count]


def sweep_errors(reduced: np.ndarray, full: np.ndarray) -> tuple[float, float]:
    """(spurious, missing): the largest distance of a reduced frequency from the nearest full
    one, and the largest mismatch of the ``n`` reduced frequencies with the ``n`` lowest full
    ones, both relative."""
    spurious = max(float(np.min(np.abs(full / f - 1.0))) for f in reduced)
    missing = float(np.max(np.abs(reduced / full[: reduced.size] - 1.0)))
    return spurious, missing


# ----------------------------------------------------------------------------- references
@pytest.mark.parametrize("name", ARMS)
def test_arm_mass_at_rest_is_the_models_mass_matrix(name):
    full = full_model(name)
    for theta2 in (0.0, 0.7, -2.2):
        q = np.zeros(full.nq)
        q[1] = theta2
        M = full.mass_matrix(q)
        for free, keep in ((False, slice(2, None)), (True, slice(1, None))):
            got = arm_mass_at_rest(full.full_bodies, theta2, joint2_free=free)
            np.testing.assert_allclose(got, M[keep, keep], rtol=0, atol=1e-14 * np.abs(M).max())


@pytest.mark.parametrize("name", ARMS)
@pytest.mark.parametrize("joints", ["locked", "pinned"])
def test_rest_frequencies_of_the_full_model_are_the_fe_modal_frequencies(name, joints):
    """The floating-frame model and the assembled FE frame span the same field: round-off."""
    full = full_model(name)
    for theta2 in (0.0, 1.3):
        got = rest_frequencies(full, theta2, joints == "pinned")[:12]
        res = arm_modes(arm(name), "free" if joints == "pinned" else "locked", theta2)
        np.testing.assert_allclose(got, res.frequencies_hz[~res.rigid][:12], rtol=1e-8)


@pytest.mark.parametrize("name", ARMS)
@pytest.mark.parametrize("joints", ["locked", "pinned"])
def test_the_reference_mesh_is_converged(name, joints):
    """The config's mesh against 8 elements a link, on the modes the criterion compares: within
    half the criterion's 2 % (measured at most 0.96 %), so the mesh cannot decide it."""
    n = reduced_model(name, "coupled").nq - 2
    for theta2 in THETA2:
        ref = full_frequencies(name, theta2, joints)[: n + 1]
        fine = fine_frequencies(name, theta2, joints, n + 4)[: n + 1]
        assert np.all(np.abs(ref / fine - 1.0) < TOL / 2), theta2


# ----------------------------------------------------------------------------- the criterion
def _criterion_cases():
    for name in ARMS:
        for joints in ("locked", "pinned"):
            for basis in BASES:
                fails = FAILS.get((name, joints, basis))
                marks = () if fails is None else pytest.mark.xfail(
                    strict=True, reason=f"measured worst spurious / missing: {fails}")
                yield pytest.param(name, joints, basis, marks=marks)


@pytest.mark.parametrize("name, joints, basis", list(_criterion_cases()))
def test_reduced_model_has_no_spurious_and_no_missing_mode_over_elbow_angles(name, joints,
                                                                            basis):
    model = reduced_model(name, basis)
    free = joints == "pinned"
    n = model.nq - 2
    for theta2 in THETA2:
        red = rest_frequencies(model, theta2, free)
        assert red.size == n
        for ref in (full_frequencies(name, theta2, joints),
                    fine_frequencies(name, theta2, joints, n + 4)):
            spurious, missing = sweep_errors(red, ref)
            assert spurious < TOL, (theta2, red, ref[: n + 1])
            assert missing < TOL, (theta2, red, ref[: n + 1])


@pytest.mark.parametrize("name, joints", [
    ("flexarm2bt_v0", "locked"), ("flexarm2bt_v0", "pinned"),
    pytest.param("flexarm2b_v0", "locked", marks=pytest.mark.xfail(strict=True, reason=(
        "measured: the 37.2 Hz top mode at theta2 = -2.5 is 2.2 % from the nearest full-model "
        "mode"))),
    pytest.param("flexarm2b_v0", "pinned", marks=pytest.mark.xfail(strict=True, reason=(
        "measured: the 62.2 Hz top mode at theta2 = -2.5 is 3.7 % from the nearest full-model "
        "mode")))])
def test_coupled_basis_fastest_mode_is_a_mode_of_the_full_model(name, joints):
    """No spurious stiff mode on the env arms: at every elbow angle the highest reduced
    frequency (the one that sizes an explicit step) lies within 2 % of a full-model one."""
    model = reduced_model(name, "coupled")
    for theta2 in THETA2:
        top = rest_frequencies(model, theta2, joints == "pinned")[-1]
        ref = full_frequencies(name, theta2, joints)
        assert np.min(np.abs(ref / top - 1.0)) < TOL, (theta2, top)


# ----------------------------------------------------------------------------- family counts
def _split(model) -> int:
    """The number of in-plane shapes of a reduced model's basis."""
    kinds = [*model.mode_kinds[0], *model.mode_kinds[1]]
    return sum(k in ("axial", "inplane") for k in kinds)


@pytest.mark.parametrize("name", ARMS)
@pytest.mark.parametrize("modes", ["full", "coupled", "clamped"])
def test_the_rest_modes_split_into_in_plane_and_out_of_plane_families(name, modes):
    """The families' frequencies together are the model's (:func:`rest_frequencies`), and a
    reduced basis has as many in each as it has shapes of that family, at every angle."""
    model = full_model(name) if modes == "full" else reduced_model(name, modes)
    for theta2 in THETA2[::2]:
        for free in (False, True):
            fam = family_frequencies(model, theta2, free)
            both = np.sort(np.concatenate([fam["inplane"], fam["outofplane"]]))
            np.testing.assert_allclose(both, rest_frequencies(model, theta2, free), rtol=1e-9,
                                       atol=1e-9)
            if modes != "full":
                assert fam["inplane"].size == _split(model)


def test_family_frequencies_refuse_a_model_whose_families_mix():
    class Tilted:
        nq, mode_kinds = 4, (("inplane",), ("outplane",))
        K = np.diag([0.0, 0.0, 1.0, 2.0])

        def mass_matrix(self, q):
            M = np.eye(4)
            M[2, 3] = M[3, 2] = 0.1
            return M

    with pytest.raises(ValueError, match="couples the in-plane and out-of-plane"):
        family_frequencies(Tilted(), 0.0)


@pytest.mark.parametrize("name", ARMS)
@pytest.mark.parametrize("basis", BASES)
def test_the_family_bound_is_below_every_bases_missing_error(name, basis):
    """:func:`family_split_bound` is a lower bound: each basis's measured "missing" error at
    each angle and joint condition is at least the bound for its split there."""
    model = reduced_model(name, basis)
    n, a = model.nq - 2, _split(model)
    full = full_model(name)
    for theta2 in THETA2:
        for joints in ("locked", "pinned"):
            free = joints == "pinned"
            bound = family_split_bound([family_frequencies(full, theta2, free)], n, a)
            _, missing = sweep_errors(rest_frequencies(model, theta2, free),
                                      full_frequencies(name, theta2, joints))
            assert missing >= bound - 1e-12, (theta2, joints, missing, bound)


@functools.cache
def family_spectra(name: str) -> tuple:
    full = full_model(name)
    return tuple(family_frequencies(full, theta2, free) for theta2 in THETA2
                 for free in (False, True))


def least_missing_error(name: str, n: int) -> float:
    return min(family_split_bound(family_spectra(name), n, a) for a in range(n + 1))


@pytest.mark.parametrize("name, n, least", [
    ("flexarm2bt_v0", 8, 0.307), ("flexarm2bt_v0", 9, 0.084), ("flexarm2bt_v0", 10, 0.267),
    ("flexarm2bt_v0", 11, 0.063), ("paper_table3_consistent", 8, 0.400),
    ("paper_table3_consistent", 10, 0.108)])
def test_no_basis_of_these_sizes_can_meet_the_criterion(name, n, least):
    """The family counts alone rule out 8-11 coordinates on the 2BT arm (and 8 and 10 on the
    Table 3 arm), whatever the shapes, fixed or dependent on the elbow angle: the least error
    over every split is far above 2 % (figures of ``docs/model_reduction.md``, to 0.05
    points)."""
    got = least_missing_error(name, n)
    assert got > TOL
    assert got == pytest.approx(least, abs=5e-4)


@pytest.mark.parametrize("name, n", [("flexarm2bt_v0", 4), ("flexarm2bt_v0", 7),
                                     ("flexarm2bt_v0", 12), ("paper_table3_consistent", 11)])
def test_the_sizes_the_family_counts_allow(name, n):
    """At these sizes one split has the families' lowest modes as the arm's lowest at every
    angle and joint condition (bound 0), so the counts do not rule the criterion out."""
    assert least_missing_error(name, n) == pytest.approx(0.0, abs=1e-12)


# ----------------------------------------------------------------------------- the basis
@pytest.mark.parametrize("name", ["flexarm2bt_v0", "flexarm2b_v0"])
def test_coupled_basis_columns_are_clamped_link_ritz_modes_of_one_kind(name):
    """The requested counts by kind, one kind a column, and in each kind the projected
    stiffness ``diag((2 pi f)^2)``: mass-normalised Ritz modes with the stated frequencies."""
    model = reduced_model(name, "coupled")
    for link, body in enumerate(model.bodies):
        counts = {k: v for k, v in COUNTS[name][link].items() if v}
        kinds = model.mode_kinds[link]
        assert {k: kinds.count(k) for k in set(kinds)} == counts
        freqs = model.mode_frequencies_hz[link]
        assert np.all(np.diff(freqs) >= 0.0)
        full_kinds = np.array(model.full_bodies[link].dof_kinds)
        for j, kind in enumerate(kinds):
            assert np.all(model.bases[link][full_kinds != kind, j] == 0.0)
        for kind in counts:
            sel = [j for j, k in enumerate(kinds) if k == kind]
            np.testing.assert_allclose(body.K[np.ix_(sel, sel)],
                                       np.diag((2 * np.pi * freqs[sel]) ** 2),
                                       rtol=0, atol=1e-9 * (2 * np.pi * freqs[sel].max()) ** 2)


#: Counts beyond the env arms' (both links alike), and how many of the lowest frequencies
#: must then match the same mesh's full model over the sweep. Measured worst: 0.016 % (3,2,2,
#: lowest 6) and 0.004 % (5,5,3, lowest 10); the coupled basis before ``COUPLED_DISCARD``
#: missed the lowest 4 by 68 % and 58 % (it spread the counts over all 14 / 26 lowest arm
#: modes, and link 2's in-plane directions went to its local high modes, not to its part of
#: the arm's first). The bound, 0.1 %, is far below that failure and well above the
#: eigensolver's precision.
CONVERGED = (((3, 2, 2), 6), ((5, 5, 3), 10))


@pytest.mark.parametrize("counts, lowest", CONVERGED)
@pytest.mark.parametrize("joints", ["locked", "pinned"])
def test_coupled_basis_converges_to_the_full_model_as_modes_are_added(counts, lowest, joints):
    """A Ritz basis of the same mesh that holds more modes reproduces the full model's lowest
    frequencies at every elbow angle (a Galerkin projection converges from above)."""
    modes = dict(zip(("inplane", "outplane", "torsion"), counts, strict=True))
    model = FlexArmModel(arm("flexarm2bt_v0"), modes=modes, basis="coupled")
    for theta2 in THETA2:
        red = rest_frequencies(model, theta2, joints == "pinned")[:lowest]
        ref = full_frequencies("flexarm2bt_v0", theta2, joints)[:lowest]
        assert np.all(red >= ref * (1 - 1e-9)), (theta2, red, ref)
        np.testing.assert_allclose(red, ref, rtol=1e-3, err_msg=f"theta2 = {theta2}")


def test_coupled_basis_with_no_modes_on_a_link_keeps_that_link_rigid():
    cfg = arm("flexarm2bt_v0")
    assert FlexArmModel(cfg, modes={"inplane": 0}, basis="coupled").nq == 2
    model = FlexArmModel(cfg, modes=({"inplane": 2}, {"inplane": 0}), basis="coupled")
    assert (model.layout.n1, model.layout.n2) == (2, 0)
    assert model.mode_kinds == (("inplane", "inplane"), ())


def test_basis_and_modes_errors_name_the_problem():
    cfg = arm("flexarm2bt_v0")
    with pytest.raises(ValueError, match="basis must be one of"):
        FlexArmModel(cfg, basis="loaded")
    with pytest.raises(ValueError, match="pair of dicts"):
        FlexArmModel(cfg, modes=({"inplane": 1},) * 3, basis="coupled")
    with pytest.raises(ValueError, match="link 2's mesh has only 5 torsion DOFs"):
        FlexArmModel(cfg, modes=({"inplane": 1}, {"torsion": 6}), basis="coupled")


def test_compiled_kernel_matches_numpy_with_the_coupled_basis():
    """The basis enters the kernel only through the projected body invariants."""
    if not kernel.available():
        pytest.skip("numba not available")
    model = reduced_model("flexarm2bt_v0", "coupled")
    rng = np.random.default_rng(7)
    X = np.zeros((5, model.nx))
    X[:, :2] = rng.uniform(-np.pi, np.pi, (5, 2))
    X[:, 2:model.nq] = rng.normal(0.0, 1e-3, (5, model.nq - 2))
    X[:, model.nq:] = rng.normal(0.0, 1e-1, (5, model.nq))
    T = rng.normal(size=(5, 2))
    ref = model.rhs(X, T)
    got = kernel.rhs_batch(X, T, kernel.pack(model))
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * np.abs(ref).max())


# ----------------------------------------------------------------------------- time domain
@pytest.mark.slow
def test_coupled_basis_tracks_table5_with_four_modes_a_link():
    """The Table 5 criterion of ``tests/test_dynamics.py`` (plane element, both joints free,
    tip deflections within 1 % of the full model's peak over 5 s) with 4 in-plane modes a
    link, one fewer than the clamped basis needs. Measured 0.10 % (link 1) and 0.61 %
    (link 2); the clamped basis with 4 modes: 0.46 %, 1.8 %."""
    from flexarm_env.config import load_config
    from flexarm_env.dynamics.integrate import simulate
    from flexarm_env.dynamics.kinematics import tip_deflections

    cfg = load_config(CONFIGS / "paper_table5.yaml")
    deflections = []
    for model in (FlexArmModel(cfg, modes=None),
                  FlexArmModel(cfg, modes={"inplane": 4}, basis="coupled")):
        traj = simulate(model, 5.0, method="DOP853", rtol=1e-9, atol=1e-11, dt_out=2e-3)
        d = tip_deflections(model, traj.states[:, : model.nq])
        deflections.append(np.stack([d.inplane[0], d.inplane[1]]))
    ref, got = deflections
    errors = np.abs(got - ref).max(axis=1) / np.abs(ref).max(axis=1)
    assert np.all(errors < 0.01), errors
