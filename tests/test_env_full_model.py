"""The env's own stepping path (default settings: reduced coupled basis, 5 elements a link,
RK8 at the automatic substeps) against the full finite-element model of the same arm (8
elements a link, no reduction, Radau at rtol 1e-9), driven by the same recorded joint
torques from the same physical start: a 3 s ``reach`` episode under full-state LQR and a 3 s
``suppress`` episode (``tests/full_model_reference.py`` records and regenerates them).

Criteria: tip B and the six tip deflections and twists within 2 % of each
quantity's peak over the episode, joint angles within 1e-3 rad. Met on ``reach`` by the joint
angles and the in-plane motion; the out-of-plane and torsion quantities and the ``suppress``
episode are strict expected failures carrying the measured figures. Both are the basis's:
the same replay on reduced models with more modes, integrated by DOP853 from the same start,
meets them (``benchmarks/basis_tracking.py``; docs/model_reduction.md).
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml
from full_model_reference import DATA, full_model, full_model_run, outputs

import flexarm_env  # noqa: F401 - registers the ids

#: Tip B (3) and the six tip quantities: error over peak, per quantity.
PEAK_FRACTION = 0.02
#: Joint angles [rad].
ANGLE_TOLERANCE = 1e-3
#: The env arm on a 19-coordinate basis (3,3,3 / 4,3,3 modes), ROS34PW2 at 32 steps a period.
FINE_CONFIG = Path(__file__).resolve().parents[1] / "configs" / "flexarm2bt_v0_fine.yaml"


@pytest.fixture(scope="module")
def reference():
    if not DATA.is_file():
        pytest.fail(f"{DATA} is missing: run python tests/full_model_reference.py")
    with np.load(DATA) as data:
        return {key: data[key] for key in data.files}


def env_run(env_id: str, task: str, seed: int, torques: np.ndarray, config=None,
            start: np.ndarray | None = None) -> np.ndarray:
    """The env's outputs under the recorded torques (the actions that give them), on its own
    arm or `config`'s, from its episode `seed`'s start or the full-model state `start`
    mapped onto its basis."""
    from flexarm_env.dynamics.kinematics import transfer_state

    env = gym.make(env_id, task=task, **({} if config is None else {"config": config}))
    env = env.unwrapped
    env.reset(seed=seed)
    if start is not None:
        env.set_state(transfer_state(full_model(env_id), env.model, start))
    states = [env.get_state().copy()]
    for tau in torques:
        env.step((tau / env.torque_limits).astype(np.float32))
        states.append(env.get_state().copy())
    return outputs(env.model, np.array(states))


LABELS = np.array(["tip x", "tip y", "tip z", "inplane 1", "inplane 2", "outplane 1",
                   "outplane 2", "twist 1", "twist 2"])
IN_PLANE = ("tip x", "tip y", "inplane 1", "inplane 2")
OUT_OF_PLANE = ("tip z", "outplane 1", "twist 1", "twist 2")


def relative_errors(reference, task: str, seed: int) -> tuple[float, dict[str, float]]:
    """``(joint-angle error [rad], {quantity: error / peak})`` of the env's episode."""
    full = reference[f"{task}_full"]
    got = env_run("FlexArm2BT-v0", task, seed, reference[f"{task}_torques"])
    assert got.shape == full.shape
    # Link 2 has no out-of-plane coordinate (the basis trades it for a third in-plane mode).
    assert np.all(got[:, 2 + list(LABELS).index("outplane 2")] == 0.0)
    peak = np.abs(full[:, 2:]).max(axis=0)
    error = np.abs(got[:, 2:] - full[:, 2:]).max(axis=0)
    return (float(np.abs(got[:, :2] - full[:, :2]).max()),
            {str(k): float(e / p) for k, e, p in zip(LABELS, error, peak, strict=True)})


def test_reach_joint_angles_and_in_plane_motion_track_the_full_fe_model(reference):
    """Measured (geometric stiffening on, both models): joint angles 9.97e-4 rad; tip x, y
    0.02 %, link 1 in-plane 1.35 %, link 2 0.02 % of their peaks."""
    angle, relative = relative_errors(reference, "reach", 3)
    assert angle < ANGLE_TOLERANCE
    for name in IN_PLANE:
        assert relative[name] < PEAK_FRACTION, (name, relative)
    # Link 2 out of plane, which the env lacks, stays small against tip B's out-of-plane
    # motion (measured: 34 um against 6.4 mm, 0.54 %).
    full = reference["reach_full"]
    tip_z = np.abs(full[:, 2 + list(LABELS).index("tip z")]).max()
    assert np.abs(full[:, 2 + list(LABELS).index("outplane 2")]).max() < PEAK_FRACTION * tip_z


@pytest.mark.xfail(strict=True, reason=(
    "measured tip z 2.3 %, link 1 out of plane 4.5 %, link 1 twist 2.9 %, link 2 "
    "twist 104 % (of a 9e-5 rad peak) of their peaks: the 8-coordinate basis does not "
    "track the full model's out-of-plane and torsion response within 2 %"))
def test_reach_out_of_plane_motion_tracks_the_full_fe_model(reference):
    _, relative = relative_errors(reference, "reach", 3)
    for name in OUT_OF_PLANE:
        assert relative[name] < PEAK_FRACTION, (name, relative)


@pytest.mark.xfail(strict=True, reason=(
    "measured from the same start (the env's, mapped onto the full mesh): the free joints "
    "drift 0.19 rad apart over 3 s under the replayed (open-loop) torques; tip y 12 %, "
    "link 1 in-plane 7.3 %, and the out-of-plane and torsion quantities 79-114 % of their "
    "peaks. The 8-coordinate basis's: the reduced model with 3,3,3 / 4,3,3 modes (19 "
    "coordinates, DOP853) from the same start drifts 1.05e-3 rad, every output within "
    "1.74 %"))
def test_suppress_tracks_the_full_fe_model(reference):
    angle, relative = relative_errors(reference, "suppress", 4)
    assert angle < ANGLE_TOLERANCE
    for name in IN_PLANE + OUT_OF_PLANE:
        assert relative[name] < PEAK_FRACTION, (name, relative)


def test_the_fine_plant_config_is_the_default_arm_but_for_its_modes_and_integrator():
    default = yaml.safe_load((FINE_CONFIG.parent / "flexarm2bt_v0.yaml").read_text())
    fine = yaml.safe_load(FINE_CONFIG.read_text())
    assert {k for k in default if default[k] != fine[k]} == {"name", "description",
                                                              "discretization", "env"}
    default["discretization"].pop("modes")
    modes = fine["discretization"].pop("modes")
    assert fine["discretization"] == default["discretization"]
    assert sum(sum(link.values()) for link in modes) == 19
    assert default["env"] == {}
    assert fine["env"] == {"integrator": "ros34pw2", "substeps": 32}
    stepper = gym.make("FlexArm2BT-v0", config=str(FINE_CONFIG)).unwrapped.core.stepper
    assert (stepper.scheme.name, stepper.substeps) == ("ros34pw2", 32)


@pytest.mark.slow
def test_the_fine_plant_tracks_the_full_fe_model_on_suppress(reference):
    """``configs/flexarm2bt_v0_fine.yaml`` (19 coordinates) through the env's own stepping
    (ROS34PW2 at 32 steps a period), from the reference's start mapped onto its basis: the
    criterion met. Measured: every tip quantity within 1.92 % of its peak (link 2's twist;
    the rest within 1.05 %), joint angles within 5.3e-4 rad (RK8 at 103 substeps on the same
    basis: 1.74 % and 1.05e-3 rad; the default arm: up to 114 % and 0.19 rad)."""
    got = env_run("FlexArm2BT-v0", "suppress", 4, reference["suppress_torques"],
                  config=str(FINE_CONFIG), start=reference["suppress_start"])
    full = reference["suppress_full"]
    peak = np.abs(full[:, 2:]).max(axis=0)
    relative = np.abs(got[:, 2:] - full[:, 2:]).max(axis=0) / peak
    assert np.all(relative < PEAK_FRACTION), dict(zip(LABELS, relative, strict=True))
    assert np.abs(got[:, :2] - full[:, :2]).max() < ANGLE_TOLERANCE


@pytest.mark.xfail(strict=True, reason=(
    "measured: link 2's twist 16.9 % of its 8.9e-5 rad peak; everything else within 0.13 %, "
    "joints 4.0e-4 rad. The basis's (DOP853 on it gives 17 %): 26 clamped coordinates reach "
    "2.02 % (docs/model_reduction.md)"))
def test_the_fine_plant_tracks_the_full_fe_model_on_reach(reference):
    """``reach`` on the fine plant, same setup as ``suppress`` above."""
    got = env_run("FlexArm2BT-v0", "reach", 3, reference["reach_torques"],
                  config=str(FINE_CONFIG), start=reference["reach_start"])
    full = reference["reach_full"]
    peak = np.abs(full[:, 2:]).max(axis=0)
    relative = np.abs(got[:, 2:] - full[:, 2:]).max(axis=0) / peak
    assert np.abs(got[:, :2] - full[:, :2]).max() < ANGLE_TOLERANCE
    named = dict(zip(LABELS, relative, strict=True))
    assert all(v < PEAK_FRACTION for k, v in named.items() if k != "twist 2"), named
    assert named["twist 2"] < PEAK_FRACTION, named


def test_stored_reference_is_what_its_integration_gives(reference):
    """The stored full-model trajectory is reproduced by integrating the first periods again
    from its stored start with its stored torques (to 1e-6 of each output's peak)."""
    model = full_model("FlexArm2BT-v0")
    torques = reference["reach_torques"][:3]
    states = full_model_run(model, reference["reach_start"], torques, 0.01, progress=False)
    stored = reference["reach_full"][: len(states)]
    scale = np.abs(reference["reach_full"]).max(axis=0)
    scale[scale == 0] = 1.0
    np.testing.assert_allclose(outputs(model, states) / scale, stored / scale, atol=1e-6)


@pytest.mark.parametrize("task", ["reach", "suppress"])
def test_rosenbrock_w_steps_the_stiff_full_model_as_radau_does(reference, task):
    """The reference path's linearly implicit option (``simulate(method="ros34pw2")``) on the
    damped full FE model, whose real eigenvalues near -5e7 1/s no explicit step can take:
    128 steps a period over the first 10 periods stay within 0.2 % of each output's peak
    against the stored Radau (rtol 1e-9) trajectory (measured 0.082 % on ``suppress``,
    0.004 % on ``reach``; over the whole 3 s episodes 0.082 % and 0.23 %; its wall time in
    ``integrate.ROS34PW2``'s docstring)."""
    from flexarm_env.dynamics.integrate import simulate

    model = full_model("FlexArm2BT-v0")
    states = [reference[f"{task}_start"]]
    for tau in reference[f"{task}_torques"][:10]:
        states.append(simulate(model, 0.01, x0=states[-1], torque=lambda t, tau=tau: tau,
                               method="ros34pw2", substeps=128, dt_out=0.01).states[-1])
    got = outputs(model, np.array(states))
    stored = reference[f"{task}_full"]
    scale = np.abs(stored).max(axis=0)
    scale[scale == 0] = 1.0
    assert np.all(np.abs(got - stored[: len(got)]) / scale < 2e-3)
