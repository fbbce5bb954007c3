"""Arm configuration: section properties, paper configs, round trips, torques and validation."""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import pickle
import re
from pathlib import Path
from typing import Any, Literal

import numpy as np
import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st

from flexarm_env.config import (
    ArmConfig,
    ConfigError,
    Damping,
    Discretization,
    InitialState,
    Link,
    ModalReduction,
    RigidBody,
    Section,
    TorqueProfile,
    config_from_dict,
    config_to_dict,
    dataclass_from_mapping,
    load_config,
)

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
PAPER_CONFIGS = [
    "paper_table2.yaml",
    "paper_table3.yaml",
    "paper_table3_consistent.yaml",
    "paper_table5.yaml",
]


def _series_torsion_constant(b: float, h: float, terms: int = 20001) -> float:
    """The Timoshenko & Goodier series summed term by term (independent of the module)."""
    a, c = max(b, h), min(b, h)
    n = np.arange(1, terms, 2, dtype=float)
    s = np.sum(np.tanh(n * np.pi * a / (2 * c)) / n**5)
    return a * c**3 / 3 * (1 - 192 * c / (np.pi**5 * a) * s)


# --------------------------------------------------------------------------------------------
# Section.rectangle
# --------------------------------------------------------------------------------------------


def test_rectangle_hand_values_and_orientation() -> None:
    b, h = 0.004, 0.04  # thin side in plane
    s = Section.rectangle(b, h)
    assert s.area == pytest.approx(1.6e-4, rel=1e-14)
    assert s.Iz == pytest.approx(0.04 * 0.004**3 / 12, rel=1e-14)  # 2.1333e-10, in plane
    assert s.Iy == pytest.approx(0.004 * 0.04**3 / 12, rel=1e-14)  # 2.1333e-8, out of plane
    assert s.Iy / s.Iz == pytest.approx((h / b) ** 2, rel=1e-12)
    assert s.Ip == pytest.approx(s.Iy + s.Iz, rel=1e-15)
    assert s.J == pytest.approx(_series_torsion_constant(b, h), rel=1e-12)


def test_rectangle_square_torsion_constant_roark() -> None:
    for a in (1.0, 0.02, 3.7):
        s = Section.rectangle(a, a)
        assert s.J / a**4 == pytest.approx(0.1406, rel=1e-3)  # Roark: 0.1406 a^4
        assert s.J / a**4 == pytest.approx(0.140577014955, rel=1e-10)  # the series, 12 digits
        assert s.Iy == s.Iz


@pytest.mark.parametrize(
    ("ratio", "k1"),
    # Timoshenko & Goodier, Theory of Elasticity, table of k1 in J = k1 a c^3 (a/c = ratio)
    [
        (1.0, 0.141),
        (1.5, 0.196),
        (2.0, 0.229),
        (2.5, 0.249),
        (3.0, 0.263),
        (4.0, 0.281),
        (5.0, 0.291),
        (10.0, 0.312),
    ],
)
def test_rectangle_torsion_constant_textbook_table(ratio: float, k1: float) -> None:
    c = 0.01
    s = Section.rectangle(c, ratio * c)
    assert s.J / (ratio * c * c**3) == pytest.approx(k1, abs=6e-4)


def test_rectangle_thin_strip_limit_uses_the_thin_side() -> None:
    # Thin side b in plane: J -> h b^3 / 3 (not b h^3 / 3), with the 1 - 0.630 b/h correction.
    b, h = 1e-4, 1.0
    s = Section.rectangle(b, h)
    assert s.J / (h * b**3 / 3) == pytest.approx(1.0, abs=1e-3)
    assert s.J < 1e-6 * (b * h**3 / 3)
    # Asymptote a c^3/3 (1 - 192/pi^5 * (31/32) zeta(5) * c/a): exact up to exp(-pi a/c) terms.
    coefficient = 192 / math.pi**5 * (31 / 32) * 1.0369277551433699
    assert coefficient == pytest.approx(0.630, abs=1e-3)
    for ratio in (20.0, 100.0, 1000.0):
        strip = Section.rectangle(1.0, ratio)
        assert strip.J / (ratio / 3) == pytest.approx(1 - coefficient / ratio, rel=1e-12)


def test_rectangle_torsion_constant_symmetric_in_b_and_h() -> None:
    assert Section.rectangle(0.0015, 0.0517).J == Section.rectangle(0.0517, 0.0015).J


@given(
    b=st.floats(min_value=1e-4, max_value=10.0, allow_nan=False),
    h=st.floats(min_value=1e-4, max_value=10.0, allow_nan=False),
)
def test_rectangle_properties_hold_for_any_sides(b: float, h: float) -> None:
    s = Section.rectangle(b, h)
    a, c = max(b, h), min(b, h)
    assert s.Ip == pytest.approx(s.Iy + s.Iz, rel=1e-14)
    assert 0 < s.J <= s.Ip
    assert s.J <= a * c**3 / 3  # the thin-strip value bounds it from above
    assert s.J >= a * c**3 / 3 * (1 - 0.6303 * c / a)  # ... and the asymptote from below
    assert s.J == pytest.approx(_series_torsion_constant(b, h, terms=2001), rel=1e-12)


@pytest.mark.parametrize(("b", "h", "path"), [(0.0, 1.0, "b"), (1.0, -0.1, "h"), (1.0, 0, "h")])
def test_rectangle_rejects_non_positive_sides(b: float, h: float, path: str) -> None:
    with pytest.raises(ConfigError, match=rf"^{path} must be > 0"):
        Section.rectangle(b, h)


def test_link_derived_properties() -> None:
    s = Section(area=2e-4, Iy=3e-9, Iz=5e-8, J=1e-9, Ip=5.3e-8)
    link = Link(length=0.5, E=2e11, G=8e10, rho=7850, section=s)
    assert link.mass_per_length == pytest.approx(7850 * 2e-4)
    assert link.mass == pytest.approx(7850 * 2e-4 * 0.5)
    assert link.EA == pytest.approx(2e11 * 2e-4)
    assert link.EIy == pytest.approx(2e11 * 3e-9)
    assert link.EIz == pytest.approx(2e11 * 5e-8)
    assert link.GJ == pytest.approx(8e10 * 1e-9)
    assert link.rho_Ip == pytest.approx(7850 * 5.3e-8)
    assert isinstance(link.rho, float)  # ints are stored as floats


# --------------------------------------------------------------------------------------------
# Paper configurations
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module", params=PAPER_CONFIGS)
def paper_config(request: pytest.FixtureRequest) -> ArmConfig:
    return load_config(CONFIGS / request.param)


def test_paper_configs_load(paper_config: ArmConfig) -> None:
    assert isinstance(paper_config, ArmConfig)
    assert paper_config.name.startswith("paper_table")
    assert paper_config.description


@pytest.mark.parametrize("name", PAPER_CONFIGS)
def test_paper_config_numbers_are_floats_for_any_yaml_reader(name: str) -> None:
    # Written as 1.0e+N: plain (YAML 1.1) PyYAML must not read any number as a string.
    def strings(node: Any) -> list[str]:
        if isinstance(node, dict):
            return [
                s
                for k, v in node.items()
                if k not in ("name", "description", "kind", "element")
                for s in strings(v)
            ]
        if isinstance(node, list):
            return [s for v in node for s in strings(v)]
        return [node] if isinstance(node, str) else []

    plain = yaml.safe_load((CONFIGS / name).read_text())
    assert strings(plain) == []
    assert config_from_dict(plain) == load_config(CONFIGS / name)


def test_paper_table2_values() -> None:
    cfg = load_config(CONFIGS / "paper_table2.yaml")
    for link in cfg.links:
        assert link.length == 1.0
        assert link.EIz == pytest.approx(5.68e5, rel=1e-12)
        assert link.section.area == 0.0419
        assert link.rho == 7850.0
        assert link.E == 2.0e11
    assert cfg.discretization.element == "plane"
    assert cfg.discretization.elements_per_link == 1
    assert cfg.discretization.modes is None
    assert cfg.gravity == (0.0, -9.81, 0.0)
    assert (cfg.torques[0].kind, cfg.torques[0].amplitude) == ("step", 0.1)
    assert (cfg.torques[1].kind, cfg.torques[1].amplitude) == ("step", 0.01)
    assert cfg.torques[0](0.5) == 0.1 and cfg.torques[1](123.0) == 0.01
    # Kelvin-Voigt eta is our assumption: 1 % of critical in the first locked-joint mode, the
    # straight arm as a 2 m clamped-free beam.
    link = cfg.links[0]
    omega1 = 1.8751040687**2 * math.sqrt(link.EIz / link.mass_per_length) / 2.0**2
    zeta1 = cfg.damping.kelvin_voigt * omega1 / 2
    assert zeta1 == pytest.approx(0.01, abs=5e-4)
    assert cfg.damping.rayleigh_alpha == cfg.damping.rayleigh_beta == 0.0


def test_paper_table3_values() -> None:
    cfg = load_config(CONFIGS / "paper_table3.yaml")
    link1, link2 = cfg.links
    for link, ei in ((link1, 14.93), (link2, 1.017)):
        assert link.length == 0.5
        assert link.EIy == pytest.approx(ei, rel=1e-3)
        assert link.EIz == pytest.approx(ei, rel=1e-3)
        assert link.EIy == link.EIz  # the paper's (physically impossible) equal pair loads
        assert link.E == 7.0e10
        assert link.G == 8.08e10
        assert link.rho == 7850.0
    for link, (b, h) in ((link1, (0.004, 0.04)), (link2, (0.0015, 0.0517))):
        rect = Section.rectangle(b, h)
        assert link.section.area == pytest.approx(b * h, rel=1e-12)
        assert link.section.J == pytest.approx(rect.J, rel=1e-4)
        assert link.section.Ip == pytest.approx(rect.Ip, rel=1e-4)
    assert cfg.discretization == Discretization(element="space", elements_per_link=5)
    assert cfg.damping == Damping()
    assert cfg.gravity == (0.0, -9.81, 0.0)
    for torque, amplitude in zip(cfg.torques, (0.05, 0.01), strict=True):
        assert (torque.kind, torque.amplitude, torque.period) == ("square", amplitude, 0.1)


def test_paper_table3_consistent_values() -> None:
    paper = load_config(CONFIGS / "paper_table3.yaml")
    cfg = load_config(CONFIGS / "paper_table3_consistent.yaml")
    for link, (b, h), ei in zip(
        cfg.links, ((0.004, 0.04), (0.0015, 0.0517)), (14.93, 1.017), strict=True
    ):
        assert link.section == Section.rectangle(b, h)
        assert link.EIz == pytest.approx(ei, rel=1e-3)  # in plane: the paper's EI
        assert link.EIy / link.EIz == pytest.approx((h / b) ** 2)  # out of plane: stiff
        assert (link.E, link.G, link.rho) == (70e9, 26e9, 2700.0)
        assert link.length == 0.5
    assert cfg.torques == paper.torques
    assert cfg.gravity == paper.gravity
    assert cfg.discretization == paper.discretization
    assert cfg.damping == paper.damping


def test_paper_table5_values() -> None:
    cfg = load_config(CONFIGS / "paper_table5.yaml")
    for link in cfg.links:
        assert link.length == 1.0
        assert link.E == 2.0e11
        assert link.section.Iz == 5e-9
        assert link.EIz == pytest.approx(1000.0, rel=1e-12)
        assert link.mass_per_length == pytest.approx(5.0, rel=1e-12)
        assert link.mass == pytest.approx(5.0, rel=1e-12)
        assert link.rho == 7850.0
    assert cfg.initial.theta == pytest.approx((0.0, math.radians(5.0)), abs=1e-15)
    assert cfg.initial.dtheta == (0.0, 0.0)
    tau1, tau2 = cfg.torques
    assert (tau1.kind, tau1.amplitude, tau1.duration, tau1.start) == ("half_sine", 2.0, 1.0, 0.0)
    assert tau1(0.5) == pytest.approx(2.0) and tau1(1.5) == 0.0
    assert tau2.kind == "zero"
    assert cfg.gravity == (0.0, 0.0, 0.0)
    assert cfg.discretization.element == "plane"
    assert cfg.discretization.elements_per_link == 4
    assert cfg.hubs == (RigidBody(), RigidBody()) and cfg.payload == RigidBody()
    assert cfg.damping == Damping()
    # Straight 2 m cantilever of these properties (Euler-Bernoulli): 1.98 Hz, near the paper's
    # 2 Hz (docs/paper_reproduction.md, Table 5).
    link = cfg.links[0]
    f1 = 1.8751040687**2 * math.sqrt(link.EIz / link.mass_per_length) / 2.0**2 / (2 * math.pi)
    assert f1 == pytest.approx(1.98, abs=0.01)


# --------------------------------------------------------------------------------------------
# Round trips
# --------------------------------------------------------------------------------------------


def _rich_config() -> ArmConfig:
    return load_config(CONFIGS / "paper_table3_consistent.yaml").replace(
        name="rich",
        hubs=[{"mass": 1.5, "inertia": 0.01}, {"mass": 0.3, "inertia": [1e-4, 2e-4, 3e-4]}],
        payload={"mass": 0.2, "inertia": [0.0, 0.0, 1e-5]},
        gravity=(0.0, 0.0, -9.81),
        damping={"kelvin_voigt": 1e-4, "rayleigh_alpha": 0.1, "rayleigh_beta": 2e-5},
        discretization={
            "element": "space",
            "elements_per_link": 3,
            "axial": True,
            "modes": {"inplane": 3, "outplane": 2, "torsion": 1, "axial": 1},
        },
        torques=[
            {"kind": "half_sine", "amplitude": -2, "start": 0.25, "duration": 1.5},
            {"kind": "square", "amplitude": 0.5, "period": 0.2, "duration": 2.0},
        ],
        initial={"theta": [0.1, -0.2], "dtheta": [0.3, 0.0]},
    )


@pytest.mark.parametrize("name", [*PAPER_CONFIGS, "rich"])
def test_round_trip_through_dict_yaml_and_json(name: str) -> None:
    cfg = _rich_config() if name == "rich" else load_config(CONFIGS / name)
    plain = config_to_dict(cfg)
    assert config_from_dict(plain) == cfg
    assert config_from_dict(yaml.safe_load(yaml.safe_dump(plain))) == cfg
    assert config_from_dict(json.loads(json.dumps(plain))) == cfg
    assert config_from_dict(copy.deepcopy(plain)) == cfg


def test_config_to_dict_layout() -> None:
    plain = config_to_dict(_rich_config())
    assert set(plain["links"][0]["section"]) == {"A", "Iy", "Iz", "J", "Ip"}
    assert plain["hubs"][0]["inertia"] == [0.0, 0.0, 0.01]  # a scalar means the z value
    assert plain["gravity"] == [0.0, 0.0, -9.81]
    assert isinstance(plain["discretization"]["modes"], dict)
    assert (
        config_to_dict(load_config(CONFIGS / "paper_table3.yaml"))["discretization"]["modes"]
        is None
    )


def test_round_trip_through_a_file(tmp_path: Path) -> None:
    cfg = _rich_config()
    path = tmp_path / "rich.yaml"
    path.write_text(yaml.safe_dump(config_to_dict(cfg)))
    assert load_config(path) == cfg
    assert load_config(str(path)) == cfg


def test_config_pickles() -> None:
    cfg = _rich_config()
    assert pickle.loads(pickle.dumps(cfg)) == cfg


# --------------------------------------------------------------------------------------------
# Torque profiles
# --------------------------------------------------------------------------------------------


def test_zero_torque() -> None:
    tau = TorqueProfile()
    assert tau(0.0) == 0.0 and tau(5.0) == 0.0
    np.testing.assert_array_equal(tau(np.linspace(0, 1, 5)), np.zeros(5))


def test_step_torque() -> None:
    tau = TorqueProfile(kind="step", amplitude=0.1, start=0.5)
    assert tau(0.0) == 0.0 and tau(0.4999) == 0.0
    assert tau(0.5) == 0.1 and tau(100.0) == 0.1
    ended = TorqueProfile(kind="step", amplitude=-3, start=1.0, duration=2.0)
    assert [ended(t) for t in (0.9, 1.0, 2.9, 3.0, 4.0)] == [0.0, -3.0, -3.0, 0.0, 0.0]


def test_square_wave_signs() -> None:
    tau = TorqueProfile(kind="square", amplitude=0.05, period=0.1)
    samples = {
        0.0: 1,
        0.01: 1,
        0.049: 1,
        0.05: -1,
        0.07: -1,
        0.099: -1,
        0.1: 1,
        0.125: 1,
        0.15: -1,
        0.3: 1,
        0.35: -1,
        1.0: 1,
        1.05: -1,
    }
    for t, sign in samples.items():
        assert tau(t) == sign * 0.05, t
    assert tau(-0.01) == 0.0  # zero before start
    # Sample times k * dt land on the intended half-period even where floor(t / half) would
    # round the wrong way (0.3 / 0.05 = 5.999999999999999).
    k = np.arange(0, 1001)
    values = tau(k * 0.01)
    expected = np.where((k // 5) % 2 == 0, 0.05, -0.05)
    np.testing.assert_array_equal(values, expected)


def test_square_wave_with_start_and_end() -> None:
    tau = TorqueProfile(kind="square", amplitude=2.0, period=1.0, start=0.5, duration=1.5)
    times = np.array([0.0, 0.49, 0.5, 0.9, 1.1, 1.6, 1.99, 2.0, 3.0])
    np.testing.assert_array_equal(tau(times), [0, 0, 2, 2, -2, 2, 2, 0, 0])


def test_half_sine_shape_and_end() -> None:
    tau = TorqueProfile(kind="half_sine", amplitude=2.0, duration=1.0, start=0.5)
    t = np.linspace(0.5, 1.5, 101)[:-1]
    np.testing.assert_allclose(tau(t), 2.0 * np.sin(np.pi * (t - 0.5)), rtol=0, atol=1e-15)
    assert tau(1.0) == pytest.approx(2.0)
    assert tau(0.75) == pytest.approx(2.0 * math.sin(math.pi / 4))
    assert tau(0.4) == 0.0 and tau(1.5) == 0.0 and tau(7.0) == 0.0
    assert np.all(tau(t) >= 0)


def test_torque_is_vectorised_and_keeps_types() -> None:
    tau = TorqueProfile(kind="half_sine", amplitude=1.0, duration=2.0)
    grid = np.linspace(-1, 3, 12).reshape(3, 4)
    out = tau(grid)
    assert isinstance(out, np.ndarray) and out.shape == (3, 4)
    np.testing.assert_array_equal(out.ravel(), [tau(float(t)) for t in grid.ravel()])
    assert type(tau(0.3)) is float
    assert type(tau(np.float64(0.3))) is float
    assert type(tau(1)) is float
    assert isinstance(tau(np.array(0.3)), np.ndarray)
    assert math.isnan(tau(float("nan")))


# --------------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------------


def _base() -> dict[str, Any]:
    explicit = {"A": 1.6e-4, "Iy": 2.1e-8, "Iz": 2.1e-10, "J": 8e-10, "Ip": 2.2e-8}
    return {
        "name": "base",
        "links": [
            {"length": 0.5, "E": 7e10, "G": 2.6e10, "rho": 2700, "section": explicit},
            {
                "length": 0.5,
                "E": 7e10,
                "G": 2.6e10,
                "rho": 2700,
                "section": {"b": 0.0015, "h": 0.0517},
            },
        ],
        "hubs": [{"mass": 0.0, "inertia": 0.0}, {"mass": 0.0, "inertia": [0, 0, 0]}],
        "payload": {"mass": 0.0, "inertia": 0.0},
        "gravity": [0.0, -9.81, 0.0],
        "damping": {"kelvin_voigt": 0.0},
        "discretization": {
            "element": "space",
            "elements_per_link": 2,
            "axial": False,
            "modes": None,
        },
        "torques": [{"kind": "square", "amplitude": 0.05, "period": 0.1}, {"kind": "zero"}],
        "initial": {"theta": [0.0, 0.0], "dtheta": [0.0, 0.0]},
    }


_DELETE = object()


def _edit(path: str, value: Any) -> dict[str, Any]:
    """The base config with the entry at ``path`` (``links[1].E``) set, or deleted."""
    data = _base()
    keys = [int(k) if k.isdigit() else k for k in re.findall(r"[^.\[\]]+", path)]
    node: Any = data
    for key in keys[:-1]:
        node = node[key]
    if value is _DELETE:
        del node[keys[-1]]
    else:
        node[keys[-1]] = value
    return data


def test_base_config_is_valid() -> None:
    cfg = config_from_dict(_base())
    assert cfg.links[1].section == Section.rectangle(0.0015, 0.0517)


BAD = [
    # non-positive or non-finite physical values
    ("links[1].E", -2e11, ["links[1].E", "must be > 0", "-2e+11"]),
    ("links[0].E", -200000000000, ["links[0].E", "-2e+11"]),
    ("links[0].length", 0, ["links[0].length", "must be > 0", "got 0"]),
    ("links[1].G", 0.0, ["links[1].G", "must be > 0"]),
    ("links[0].rho", -1, ["links[0].rho", "-1"]),
    ("links[0].E", float("nan"), ["links[0].E", "finite", "nan"]),
    ("links[0].E", float("inf"), ["links[0].E", "finite", "inf"]),
    ("links[0].section.A", 0.0, ["links[0].section.A", "must be > 0"]),
    ("links[0].section.Iy", -1e-9, ["links[0].section.Iy", "-1e-09"]),
    ("links[0].section.Iz", 0, ["links[0].section.Iz", "must be > 0"]),
    ("links[0].section.J", -1.0, ["links[0].section.J", "must be > 0"]),
    ("links[0].section.Ip", 0, ["links[0].section.Ip", "must be > 0"]),
    ("links[0].section.J", 3e-8, ["links[0].section.J", "<= Ip", "3e-08"]),
    ("links[1].section.b", 0.0, ["links[1].section.b", "must be > 0"]),
    ("links[1].section.h", -0.05, ["links[1].section.h", "-0.05"]),
    # sections: mixed, neither, incomplete, unknown keys
    (
        "links[1].section",
        {"b": 0.01, "h": 0.02, "A": 2e-4},
        ["links[1].section", "mixes", "b, h", "A"],
    ),
    ("links[1].section", {}, ["links[1].section", "either b, h"]),
    ("links[1].section", {"b": 0.01}, ["links[1].section.h", "required"]),
    ("links[0].section.J", _DELETE, ["links[0].section.J", "required"]),
    ("links[0].section.Ixx", 1.0, ["links[0].section.Ixx", "not a valid key", "Iy"]),
    ("links[0].section", 0.01, ["links[0].section", "mapping", "0.01"]),
    # unknown and missing keys
    ("colour", "red", ["colour", "not a valid key", "links", "gravity"]),
    ("links[0].Ee", 7e10, ["links[0].Ee", "not a valid key", "length, E, G, rho, section"]),
    ("discretization.n_elements", 3, ["discretization.n_elements", "elements_per_link"]),
    ("damping.eta", 0.1, ["damping.eta", "kelvin_voigt"]),
    ("gravity", _DELETE, ["gravity", "required"]),
    ("links", _DELETE, ["links", "required"]),
    ("links[0].E", _DELETE, ["links[0].E", "required"]),
    ("links[1].section", _DELETE, ["links[1].section", "required"]),
    # wrong types
    ("links[0].E", "7e10", ["links[0].E", "must be a number", "'7e10' (str)"]),
    ("links[0].E", True, ["links[0].E", "must be a number", "True (bool)"]),
    ("links[0].length", None, ["links[0].length", "must be a number", "None"]),
    ("gravity", [0.0, "9.81", 0.0], ["gravity[1]", "'9.81'"]),
    ("gravity", [0.0, False, 0.0], ["gravity[1]", "False (bool)"]),
    ("gravity", "down", ["gravity", "list", "'down'"]),
    ("name", 3, ["name", "must be a string", "3"]),
    ("discretization.axial", "no", ["discretization.axial", "true or false", "'no'"]),
    ("discretization.elements_per_link", 2.5, ["elements_per_link", "integer", "2.5"]),
    ("discretization.elements_per_link", True, ["elements_per_link", "integer", "True"]),
    ("links[0]", [1, 2], ["links[0]", "must be a mapping", "[1, 2] (list)"]),
    ("damping", 0.1, ["damping", "must be a mapping"]),
    # vectors and lists of the wrong length
    ("links", [_base()["links"][0]], ["links", "exactly 2", "found 1"]),
    ("links", [_base()["links"][0]] * 3, ["links", "exactly 2", "found 3"]),
    ("gravity", [0.0, -9.81], ["gravity", "exactly 3", "found 2", "[0.0, -9.81]"]),
    ("hubs", [{}, {}, {}], ["hubs", "exactly 2"]),
    ("hubs[1].inertia", [0.0, 0.0], ["hubs[1].inertia", "exactly 3"]),
    ("initial.theta", [0.0, 0.1, 0.2], ["initial.theta", "exactly 2"]),
    ("torques", [{"kind": "zero"}], ["torques", "exactly 2"]),
    ("initial.dtheta", [0.0, float("nan")], ["initial.dtheta[1]", "finite"]),
    # negative masses, inertias, damping
    ("hubs[0].mass", -1.0, ["hubs[0].mass", "must be >= 0", "-1.0"]),
    ("hubs[1].inertia", -0.1, ["hubs[1].inertia[2]", ">= 0", "-0.1"]),
    ("payload.mass", -2, ["payload.mass", ">= 0"]),
    ("payload.inertia", [0.0, -1e-3, 0.0], ["payload.inertia[1]", "-0.001"]),
    ("damping.kelvin_voigt", -1e-3, ["damping.kelvin_voigt", ">= 0", "-0.001"]),
    ("damping.rayleigh_alpha", -0.5, ["damping.rayleigh_alpha", "-0.5"]),
    ("damping.rayleigh_beta", -1e-6, ["damping.rayleigh_beta", "-1e-06"]),
    # discretization
    ("discretization.elements_per_link", 0, ["discretization.elements_per_link", ">= 1"]),
    ("discretization.element", "beam", ["discretization.element", "'plane', 'space'", "'beam'"]),
    ("discretization.modes", {"inplane": -1}, ["discretization.modes.inplane", ">= 0", "-1"]),
    (
        "discretization.modes",
        {"inplane": 0, "outplane": 0, "torsion": 0},
        ["discretization.modes", "at least one mode"],
    ),
    ("discretization.modes", {"axial": 1}, ["discretization.modes.axial", "axial: false", "got 1"]),
    ("discretization.modes", {"inplane": 5}, ["discretization.modes.inplane", "<= 4", "got 5"]),
    ("discretization.modes", {"inplane": 2, "outplane": 2, "torsion": 3},
     ["discretization.modes.torsion", "<= 2"]),
    ("discretization.modes", {"bending": 3}, ["discretization.modes.bending", "inplane"]),
    # torques
    ("torques[0].kind", "sawtooth", ["torques[0].kind", "'sawtooth'", "'half_sine'"]),
    ("torques[0].period", _DELETE, ["torques[0].period", "required", "square"]),
    ("torques[0].period", 0.0, ["torques[0].period", "must be > 0"]),
    ("torques[0].period", -0.1, ["torques[0].period", "-0.1"]),
    (
        "torques[1]",
        {"kind": "half_sine", "amplitude": 2.0},
        ["torques[1].duration", "required", "half_sine"],
    ),
    (
        "torques[1]",
        {"kind": "half_sine", "amplitude": 2.0, "duration": 0},
        ["torques[1].duration", "must be > 0"],
    ),
    (
        "torques[1]",
        {"kind": "step", "amplitude": 1.0, "duration": -1.0},
        ["torques[1].duration", "must be > 0"],
    ),
    ("torques[1]", {"kind": "zero", "amplitude": 1.0}, ["torques[1].amplitude", "'zero'"]),
    (
        "torques[1]",
        {"kind": "step", "amplitude": 1.0, "period": 0.1},
        ["torques[1].period", "'square' only"],
    ),
    ("torques[0].amplitude", float("inf"), ["torques[0].amplitude", "finite"]),
]


@pytest.mark.parametrize(
    ("path", "value", "expected"), BAD,
    ids=[f"{p}={'<deleted>' if v is _DELETE else repr(v)}"[:60] for p, v, _ in BAD]
)
def test_invalid_config_raises_config_error_naming_path_and_value(
    path: str, value: Any, expected: list[str]
) -> None:
    with pytest.raises(ConfigError) as info:
        config_from_dict(_edit(path, value), source="bad.yaml")
    message = str(info.value)
    assert message.startswith("bad.yaml: ")
    assert "\n" not in message
    for text in expected:
        assert text in message, (text, message)
    assert isinstance(info.value, ValueError)


def test_error_paths_are_exact() -> None:
    with pytest.raises(ConfigError) as info:
        config_from_dict(_edit("links[1].E", -2e11))
    assert str(info.value) == "links[1].E must be > 0, got -2e+11"
    assert info.value.path == "links[1].E"
    assert info.value.value == -2e11


def test_top_level_must_be_a_mapping() -> None:
    for data in ([1, 2], None, "arm", 3.0):
        with pytest.raises(ConfigError, match="configuration must be a mapping"):
            config_from_dict(data)  # type: ignore[arg-type]


def test_plane_element_ignores_out_of_plane_mode_counts() -> None:
    cfg = config_from_dict(
        _edit(
            "discretization",
            {
                "element": "plane",
                "elements_per_link": 1,
                "modes": {"inplane": 2, "outplane": 7, "torsion": 9},
            },
        )
    )
    assert cfg.discretization.modes == ModalReduction(inplane=2, outplane=7, torsion=9)
    with pytest.raises(ConfigError, match="modes.inplane must be <= 2"):
        cfg.with_discretization(modes={"inplane": 3})


def test_axial_modes_need_axial_dofs() -> None:
    cfg = config_from_dict(_edit("discretization.axial", True))
    cfg = cfg.with_discretization(modes={"inplane": 2, "outplane": 2, "axial": 1})
    assert cfg.discretization.modes.axial == 1
    with pytest.raises(ConfigError, match=r"^discretization\.modes\.axial must be 0"):
        cfg.with_discretization(axial=False)


def test_modes_per_link_and_basis() -> None:
    """``modes`` takes one count set for both links or a list of two; ``basis`` reaches the
    model; a count above a link's mesh names that link."""
    cfg = config_from_dict(_edit("discretization.elements_per_link", 3))
    pair = cfg.with_discretization(
        modes=[{"inplane": 2, "outplane": 1, "torsion": 1},
               {"inplane": 3, "outplane": 0, "torsion": 1}],
        basis="coupled")
    assert pair.discretization.modes == (ModalReduction(inplane=2, outplane=1, torsion=1),
                                         ModalReduction(inplane=3, outplane=0, torsion=1))
    one = cfg.with_discretization(modes={"inplane": 2})
    assert one.discretization.link_modes == (ModalReduction(inplane=2),) * 2
    assert cfg.with_discretization(modes=None).discretization.link_modes is None
    from flexarm_env.dynamics.model import FlexArmModel

    model = FlexArmModel(pair)
    assert model.basis == "coupled"
    assert [kinds.count("inplane") for kinds in model.mode_kinds] == [2, 3]
    assert [kinds.count("outplane") for kinds in model.mode_kinds] == [1, 0]
    with pytest.raises(ConfigError, match=r"^discretization\.modes\[1\]\.inplane must be <= 6"):
        cfg.with_discretization(modes=[{"inplane": 2}, {"inplane": 7}])
    with pytest.raises(ConfigError, match=r"discretization\.modes must be a list of exactly 2"):
        cfg.with_discretization(modes=[{"inplane": 2}])
    with pytest.raises(ConfigError, match=r"discretization\.basis must be one of"):
        cfg.with_discretization(basis="loaded")
    plain = config_to_dict(pair)
    assert config_from_dict(json.loads(json.dumps(plain))) == pair
    assert plain["discretization"]["basis"] == "coupled"


def test_shear_modulus_is_not_checked_against_young_modulus() -> None:
    # The paper's Table 3 pairs E = 70 GPa with G = 80.8 GPa (nu < 0): it must still load.
    cfg = config_from_dict(_edit("links[0].G", 8.08e10))
    assert cfg.links[0].G > cfg.links[0].E / 2


def test_direct_construction_validates() -> None:
    section = Section.rectangle(0.01, 0.02)
    with pytest.raises(ConfigError, match=r"^E must be > 0, got -2e\+11$"):
        Link(length=1.0, E=-2e11, G=8e10, rho=7850, section=section)
    with pytest.raises(ConfigError, match=r"^inertia\[0\] must be >= 0"):
        RigidBody(mass=1.0, inertia=(-1.0, 0.0, 0.0))
    with pytest.raises(ConfigError, match="^ModalReduction must keep at least one mode"):
        ModalReduction(0, 0, 0, 0)
    with pytest.raises(ConfigError, match=r"^J must be <= Ip"):
        Section(area=1.0, Iy=1.0, Iz=1.0, J=3.0, Ip=2.0)
    with pytest.raises(ConfigError, match=r"^links must be a list of exactly 2"):
        ArmConfig(links=(Link(length=1, E=1, G=1, rho=1, section=section),), gravity=(0, 0, 0))
    with pytest.raises(TypeError):
        ArmConfig(gravity=(0, 0, 0))  # type: ignore[call-arg]  # links are required
    with pytest.raises(TypeError):
        ArmConfig(links=(None, None))  # type: ignore[call-arg]  # gravity is required


def test_rigid_body_scalar_inertia_is_the_joint_axis_value() -> None:
    assert RigidBody(mass=1, inertia=0.25).inertia == (0.0, 0.0, 0.25)  # type: ignore[arg-type]
    cfg = config_from_dict(_edit("payload", {"mass": 0.1, "inertia": 2e-3}))
    assert cfg.payload == RigidBody(mass=0.1, inertia=(0.0, 0.0, 2e-3))
    assert config_from_dict(_edit("payload", {"inertia": [1, 2, 3]})).payload.inertia == (
        1.0,
        2.0,
        3.0,
    )


def test_defaults() -> None:
    data = _base()
    for key in ("name", "hubs", "payload", "damping", "discretization", "torques", "initial"):
        del data[key]
    cfg = config_from_dict(data)
    assert cfg.name == "arm" and cfg.description == ""
    assert cfg.hubs == (RigidBody(), RigidBody()) and cfg.payload == RigidBody()
    assert cfg.damping == Damping(0.0, 0.0, 0.0)
    assert cfg.discretization == Discretization("space", 5, False, None)
    assert cfg.torques == (TorqueProfile(), TorqueProfile())
    assert cfg.initial == InitialState((0.0, 0.0), (0.0, 0.0))
    assert ModalReduction() == ModalReduction(inplane=5, outplane=5, torsion=1, axial=0)


# --------------------------------------------------------------------------------------------
# replace / with_discretization
# --------------------------------------------------------------------------------------------


def test_replace_is_validated() -> None:
    cfg = config_from_dict(_base())
    moved = cfg.replace(gravity=[0, 0, -9.81], name="horizontal")
    assert moved.gravity == (0.0, 0.0, -9.81) and moved.name == "horizontal"
    assert cfg.gravity == (0.0, -9.81, 0.0)  # the original is untouched
    with pytest.raises(ConfigError, match=r"^gravity must be a list of exactly 3"):
        cfg.replace(gravity=[0, 1])
    with pytest.raises(ConfigError, match=r"^hubs\[0\]\.mass must be >= 0"):
        cfg.replace(hubs=[{"mass": -1}, {}])
    with pytest.raises(ConfigError, match=r"^gravitation is not a valid key; allowed keys: name"):
        cfg.replace(gravitation=(0, 0, 0))


def test_with_discretization() -> None:
    cfg = load_config(CONFIGS / "paper_table3.yaml")
    fine = cfg.with_discretization(elements_per_link=10, element="plane")
    assert fine.discretization == Discretization(element="plane", elements_per_link=10)
    assert fine.links == cfg.links and cfg.discretization.elements_per_link == 5
    reduced = cfg.with_discretization(modes={"inplane": 3, "outplane": 2, "torsion": 1})
    assert reduced.discretization.modes == ModalReduction(3, 2, 1, 0)
    with pytest.raises(ConfigError, match=r"^discretization\.elements_per_link must be >= 1"):
        cfg.with_discretization(elements_per_link=0)
    with pytest.raises(ConfigError, match=r"^discretization\.element must be one of"):
        cfg.with_discretization(element="solid")
    with pytest.raises(ConfigError, match=r"^discretization\.elements is not a valid key"):
        cfg.with_discretization(elements=3)


# --------------------------------------------------------------------------------------------
# Files
# --------------------------------------------------------------------------------------------


def test_missing_file_raises_file_not_found_naming_the_path(tmp_path: Path) -> None:
    path = tmp_path / "nowhere" / "arm.yaml"
    with pytest.raises(FileNotFoundError) as info:
        load_config(path)
    assert str(path) in str(info.value)
    assert info.value.filename == str(path)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("links: [1, 2\ngravity: [0, 0, 0]\n", "not valid YAML"),
        ("name: a\n  bad: indentation\n", "not valid YAML"),
        ("name: a\nname: b\n", "duplicate key 'name'"),
        ("", "configuration must be a mapping"),
        ("- 1\n- 2\n", "configuration must be a mapping"),
    ],
)
def test_malformed_yaml_raises_config_error_naming_the_file(
    tmp_path: Path, text: str, expected: str
) -> None:
    path = tmp_path / "broken.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert str(path) in str(info.value)
    assert expected in str(info.value)


def test_invalid_value_in_file_names_file_and_key_path(tmp_path: Path) -> None:
    path = tmp_path / "arm.yaml"
    path.write_text(yaml.safe_dump(_edit("links[1].E", -2e11)))
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert str(info.value) == f"{path}: links[1].E must be > 0, got -2e+11"


def test_yaml_exponents_without_dot_or_sign_are_floats(tmp_path: Path) -> None:
    # Plain YAML 1.1 (PyYAML) reads 7e10 and 7.0e10 as strings; the loader reads them as floats.
    text = (
        yaml.safe_dump(_base()).replace("70000000000.0", "7e10").replace("26000000000.0", "2.6e10")
    )
    assert "7e10" in text and "2.6e10" in text
    path = tmp_path / "exp.yaml"
    path.write_text(text)
    cfg = load_config(path)
    assert cfg.links[0].E == 7e10 and cfg.links[0].G == 2.6e10
    assert yaml.safe_load(path.read_text())["links"][0]["E"] == "7e10"  # why the loader exists


# --------------------------------------------------------------------------------------------
# Dataclass hygiene and the generic loader
# --------------------------------------------------------------------------------------------

ALL_CLASSES = [
    Section,
    Link,
    RigidBody,
    Damping,
    ModalReduction,
    Discretization,
    TorqueProfile,
    InitialState,
    ArmConfig,
]


def test_frozen() -> None:
    cfg = _rich_config()
    instances = [
        cfg,
        cfg.links[0],
        cfg.links[0].section,
        cfg.hubs[0],
        cfg.damping,
        cfg.discretization,
        cfg.discretization.modes,
        cfg.torques[0],
        cfg.initial,
    ]
    assert {type(obj) for obj in instances} == set(ALL_CLASSES)
    for obj in instances:
        name = dataclasses.fields(obj)[0].name
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(obj, name, getattr(obj, name))
    assert isinstance(cfg.gravity, tuple) and isinstance(cfg.links, tuple)
    assert isinstance(cfg.hubs[1].inertia, tuple) and isinstance(cfg.initial.theta, tuple)
    hash(cfg)  # frozen all the way down


@pytest.mark.parametrize("cls", ALL_CLASSES)
def test_no_mutable_defaults(cls: type) -> None:
    for f in dataclasses.fields(cls):
        assert f.default_factory is dataclasses.MISSING, f.name
        if f.default is not dataclasses.MISSING:
            hash(f.default)  # immutable (tuples, frozen dataclasses, numbers, str, None)
            assert not isinstance(f.default, (list, dict, set, np.ndarray)), f.name


def test_numpy_inputs_are_normalised() -> None:
    cfg = config_from_dict(_edit("gravity", np.array([0.0, -9.81, 0.0])))
    assert cfg.gravity == (0.0, -9.81, 0.0) and type(cfg.gravity[1]) is float
    cfg = config_from_dict(_edit("discretization.elements_per_link", np.int64(3)))
    assert type(cfg.discretization.elements_per_link) is int


@dataclasses.dataclass(frozen=True)
class _Settings:
    dt: float = dataclasses.field(default=0.01, metadata={"gt": 0})
    substeps: int = 10
    mode: Literal["train", "eval"] = "train"
    limits: tuple[float, float] = (1.0, 1.0)
    damping: Damping = Damping()
    scale: float | None = None


@dataclasses.dataclass(frozen=True)
class _Outer:
    settings: _Settings
    names: tuple[str, ...] = ()


def test_dataclass_from_mapping_for_other_dataclasses() -> None:
    s = dataclass_from_mapping(_Settings, {"dt": 1, "limits": [2, 3], "damping": {}}, "env")
    assert s == _Settings(dt=1.0, limits=(2.0, 3.0))
    assert type(s.dt) is float
    outer = dataclass_from_mapping(_Outer, {"settings": {"mode": "eval"}, "names": ["a", "b"]}, "")
    assert outer == _Outer(settings=_Settings(mode="eval"), names=("a", "b"))
    cases = [
        ({"dt": 0}, "env.dt must be > 0, got 0"),
        ({"dt": "fast"}, "env.dt must be a number, got 'fast' (str)"),
        ({"substeps": 1.5}, "env.substeps must be an integer, got 1.5"),
        ({"mode": "test"}, "env.mode must be one of 'train', 'eval', got 'test' (str)"),
        ({"limits": [1]}, "env.limits must be a list of exactly 2 entries (found 1)"),
        ({"damping": {"kelvin_voigt": -1}}, "env.damping.kelvin_voigt must be >= 0"),
        ({"scale": True}, "env.scale must be a number, got True (bool)"),
        ({"dtt": 0.1}, "env.dtt is not a valid key; allowed keys: dt, substeps, mode"),
    ]
    for data, expected in cases:
        with pytest.raises(ConfigError) as info:
            dataclass_from_mapping(_Settings, data, "env")
        assert str(info.value).startswith(expected), str(info.value)
    with pytest.raises(ConfigError, match=r"^settings is required"):
        dataclass_from_mapping(_Outer, {}, "")
    with pytest.raises(ConfigError, match=r"^outer\.settings\.dt must be > 0"):
        dataclass_from_mapping(_Outer, {"settings": {"dt": -1}}, "outer")
    with pytest.raises(ConfigError, match=r"^outer\.names\[1\] must be a string"):
        dataclass_from_mapping(_Outer, {"settings": {}, "names": ["a", 2]}, "outer")
    with pytest.raises(ConfigError, match=r"^_Settings must be a mapping"):
        dataclass_from_mapping(_Settings, [1], "")


def test_config_error_composition() -> None:
    err = ConfigError("must be >= 0", "[1]", -1.0)
    assert str(err) == "[1] must be >= 0, got -1.0"
    assert str(err.at("gravity")) == "gravity[1] must be >= 0, got -1.0"
    assert str(err.at("gravity").at("arm")) == "arm.gravity[1] must be >= 0, got -1.0"
    assert err.at("") is err
    assert str(err.at("x").from_source("f.yaml")) == "f.yaml: x[1] must be >= 0, got -1.0"
    assert str(ConfigError("something is off")) == "something is off"
    assert str(pickle.loads(pickle.dumps(err.at("gravity")))) == str(err.at("gravity"))
