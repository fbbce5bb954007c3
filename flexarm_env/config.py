"""Configuration of the two-link flexible arm: its frozen dataclasses and their YAML layout.

An :class:`ArmConfig` describes one physical case: two links (material and section), hubs and
payload, gravity, damping, the finite-element discretization and the joint-torque inputs used by
the paper's open-loop scenarios. Every dataclass validates itself on construction, so an
``ArmConfig`` built by hand, by :meth:`ArmConfig.replace` or from YAML is always valid. Each
failure is a single :class:`ConfigError` whose message names the key path and the value, e.g.
``links[1].E must be > 0, got -2e+11``.

YAML layout (see ``configs/paper_table3.yaml``)::

    name: paper_table3
    description: ...
    links:                                   # exactly two
      - {length: 0.5, E: 7.0e+10, G: 8.08e+10, rho: 7850,
         section: {A: 1.6e-4, Iy: ..., Iz: ..., J: ..., Ip: ...}}   # explicit section
      - {length: 0.5, E: ..., G: ..., rho: ..., section: {b: 0.0015, h: 0.0517}}  # rectangle
    hubs: [{mass: 0.0, inertia: 0.0}, {mass: 0.0, inertia: [0, 0, 0]}]   # optional, default 0
    payload: {mass: 0.0, inertia: 0.0}                                    # optional, default 0
    gravity: [0.0, -9.81, 0.0]                                            # required
    damping: {kelvin_voigt: 0.0}                                          # optional, default 0
    discretization: {element: space, elements_per_link: 5, axial: false, modes: null,
                     basis: clamped}   # modes: one {inplane: .., ...} or a list of two
    torques: [{kind: square, amplitude: 0.05, period: 0.1}, {kind: zero}]  # optional, default 0
    initial: {theta: [0.0, 0.0], dtheta: [0.0, 0.0]}                      # optional, default 0

Notes
-----
- ``gravity`` has no default: the paper's vertical arm (gravity in the plane of motion) and a
  horizontal arm (gravity out of plane, or none) are different physical problems, so a config
  must say which it is.
- Sections use the project's axis convention: ``b`` is the width along the link's local y (in
  the plane of joint motion), ``h`` the height along local z, so ``Iz = h b^3 / 12`` governs
  in-plane bending. Beyond positivity and ``J <= Ip`` no consistency between ``A, Iy, Iz, J, Ip``
  is enforced: the paper's Table 3 gives ``EIy = EIz`` for a 4 cm x 4 mm strip, and it must load.
- With ``element: plane`` only in-plane bending (and axial, if enabled) exists; the
  ``outplane`` and ``torsion`` counts of :class:`ModalReduction` are then ignored.
- The YAML reader is PyYAML's safe loader with two changes: ``7e10`` and ``7.0e10`` are read as
  floats (YAML 1.2; plain YAML 1.1 reads them as strings), and duplicate keys are an error
  (:func:`flexarm_env.yamlio.read_yaml`). The validation is :mod:`flexarm_env.validation`'s;
  this module re-exports its :class:`ConfigError` and :func:`dataclass_from_mapping`.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import os
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, overload

import numpy as np

from flexarm_env.limits import fe_bytes, over_limit
from flexarm_env.validation import (
    ConfigError,
    Validated,
    check_bounds,
    coerce,
    dataclass_from_mapping,
    format_key,
    format_value,
    non_negative,
    positive,
    replace_validated,
)
from flexarm_env.yamlio import read_yaml


def _shipped_config_dir() -> Path:
    """Where the shipped YAML configurations are: inside the installed package (wheels carry
    a copy, see ``setup.py``) or, for a source checkout / editable install, the repository's
    top-level ``configs/``."""
    packaged = Path(__file__).resolve().parent / "configs"
    return packaged if packaged.is_dir() else Path(__file__).resolve().parents[1] / "configs"


#: Folder of the shipped configurations (paper cases, env defaults, hyperparameters).
CONFIG_DIR = _shipped_config_dir()

__all__ = [
    "CONFIG_DIR",
    "ArmConfig",
    "ConfigError",
    "Damping",
    "Discretization",
    "InitialState",
    "Link",
    "ModalReduction",
    "RigidBody",
    "Section",
    "TorqueProfile",
    "config_from_dict",
    "config_to_dict",
    "dataclass_from_mapping",
    "load_config",
    "read_yaml",
]

# --------------------------------------------------------------------------------------------
# Sections and links
# --------------------------------------------------------------------------------------------

# sum over odd n of 1/n^5 = (1 - 2^-5) zeta(5)
_ODD_ZETA5 = (31.0 / 32.0) * 1.0369277551433699263


def _rectangle_torsion_constant(b: float, h: float) -> float:
    """Saint-Venant torsion constant of a solid b x h rectangle (Timoshenko & Goodier series).

    ``J = a c^3/3 (1 - 192 c/(pi^5 a) sum_{n odd} tanh(n pi a/(2c))/n^5)``, a >= c. The sum is
    evaluated as ``sum 1/n^5 - sum (1 - tanh x_n)/n^5``; the second series decays like
    ``exp(-n pi a/c)`` and is summed until its terms no longer change the result.
    """
    a, c = max(b, h), min(b, h)
    correction = 0.0
    n = 1
    while True:
        x = n * math.pi * a / (2.0 * c)
        term = 2.0 / (math.exp(2.0 * x) + 1.0) / n**5 if x < 350.0 else 0.0  # 1 - tanh(x)
        correction += term
        if term <= 1e-17 * _ODD_ZETA5:
            break
        n += 2
    series = _ODD_ZETA5 - correction
    return a * c**3 / 3.0 * (1.0 - 192.0 * c / (math.pi**5 * a) * series)


@dataclass(frozen=True)
class Section(Validated):
    """Cross-section properties of a link.

    Attributes
    ----------
    area : float
        A [m^2].
    Iy : float
        Second moment about local y [m^4]: out-of-plane bending (w, ``theta_y = -w'``).
    Iz : float
        Second moment about local z [m^4]: in-plane bending (v, ``theta_z = v'``).
    J : float
        Saint-Venant torsion constant [m^4]; torsional stiffness is ``G J``. Must not exceed Ip.
    Ip : float
        Polar second moment [m^4]; torsional inertia per length is ``rho Ip``.

    Notes
    -----
    In YAML a section is either explicit, ``{A, Iy, Iz, J, Ip}``, or a solid rectangle,
    ``{b, h}`` (see :meth:`rectangle`); mixing the two is an error.
    """

    area: float = positive()
    Iy: float = positive()
    Iz: float = positive()
    J: float = positive()
    Ip: float = positive()

    _EXPLICIT_KEYS: typing.ClassVar[tuple[str, ...]] = ("A", "Iy", "Iz", "J", "Ip")
    _RECTANGLE_KEYS: typing.ClassVar[tuple[str, ...]] = ("b", "h")

    def _check(self) -> None:
        if self.J > self.Ip:
            raise ConfigError(
                f"must be <= Ip = {format_value(self.Ip)} (a torsion constant never exceeds the "
                "polar moment)",
                "J",
                self.J,
            )

    @classmethod
    def rectangle(cls, b: float, h: float) -> Section:
        """Solid rectangle: `b` along local y (in plane), `h` along local z (out of plane).

        Parameters
        ----------
        b, h : float
            Width (in plane) and height (out of plane) [m], both > 0.

        Returns
        -------
        Section
            ``A = b h``, ``Iz = h b^3/12``, ``Iy = b h^3/12``, ``Ip = Iy + Iz`` and ``J`` the
            exact Saint-Venant series (about ``0.1406 a^4`` for a square of side a, and
            ``a c^3/3 (1 - 0.630 c/a)`` for a thin strip with sides a >> c).
        """
        b = coerce(b, float, "b")
        check_bounds(b, {"gt": 0}, "b")
        h = coerce(h, float, "h")
        check_bounds(h, {"gt": 0}, "h")
        iy = b * h**3 / 12.0
        iz = h * b**3 / 12.0
        return cls(area=b * h, Iy=iy, Iz=iz, J=_rectangle_torsion_constant(b, h), Ip=iy + iz)

    @classmethod
    def _config_from_mapping(cls, data: Any) -> Section:
        explicit, rect = cls._EXPLICIT_KEYS, cls._RECTANGLE_KEYS
        either = "either b, h (rectangle) or A, Iy, Iz, J, Ip (explicit)"
        if not isinstance(data, Mapping):
            raise ConfigError(f"must be a mapping with {either}", "", data)
        for key in data:
            if key not in explicit and key not in rect:
                raise ConfigError(f"is not a valid key; allowed keys: {either}", format_key(key))
        given_rect = [k for k in rect if k in data]
        given_explicit = [k for k in explicit if k in data]
        if given_rect and given_explicit:
            raise ConfigError(
                f"mixes rectangle keys ({', '.join(given_rect)}) with explicit keys "
                f"({', '.join(given_explicit)}); give {either}",
                "",
                data,
            )
        if not given_rect and not given_explicit:
            raise ConfigError(f"must give {either}", "", data)
        if given_rect:
            for key in rect:
                if key not in data:
                    raise ConfigError("is required for a rectangle section (b and h)", key)
            return cls.rectangle(data["b"], data["h"])
        for key in explicit:
            if key not in data:
                raise ConfigError("is required for an explicit section (A, Iy, Iz, J, Ip)", key)
        try:
            return cls(area=data["A"], Iy=data["Iy"], Iz=data["Iz"], J=data["J"], Ip=data["Ip"])
        except ConfigError as exc:
            if exc.path == "area":
                raise exc.with_path("A") from None
            raise


@dataclass(frozen=True)
class Link(Validated):
    """One flexible link: an Euler-Bernoulli beam of uniform material and section.

    Attributes
    ----------
    length : float
        L [m].
    E : float
        Young's modulus [Pa].
    G : float
        Shear modulus [Pa]. Not checked against E (the paper's Table 3 pairs aluminium's E with
        steel's G).
    rho : float
        Density [kg/m^3].
    section : Section
        Cross-section.
    """

    length: float = positive()
    E: float = positive()
    G: float = positive()
    rho: float = positive()
    section: Section

    @property
    def mass_per_length(self) -> float:
        """rho A [kg/m]."""
        return self.rho * self.section.area

    @property
    def mass(self) -> float:
        """rho A L [kg]."""
        return self.mass_per_length * self.length

    @property
    def EA(self) -> float:
        """Axial stiffness E A [N]."""
        return self.E * self.section.area

    @property
    def EIy(self) -> float:
        """Out-of-plane bending stiffness E Iy [N m^2]."""
        return self.E * self.section.Iy

    @property
    def EIz(self) -> float:
        """In-plane bending stiffness E Iz [N m^2]."""
        return self.E * self.section.Iz

    @property
    def GJ(self) -> float:
        """Torsional stiffness G J [N m^2]."""
        return self.G * self.section.J

    @property
    def rho_Ip(self) -> float:
        """Torsional (polar) mass moment of inertia per length rho Ip [kg m]."""
        return self.rho * self.section.Ip


# --------------------------------------------------------------------------------------------
# Rigid bodies, damping, discretization
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RigidBody(Validated):
    """A hub or payload: a rigid body at a node of a link.

    Attributes
    ----------
    mass : float
        [kg], >= 0.
    inertia : tuple of 3 floats
        Principal moments of inertia [kg m^2], >= 0, about axes through its centre of mass
        (the node it sits on) parallel to the local (x, y, z) axes of the link it rides on.
        A single number (in YAML or here) means ``(0, 0, value)``: the joint-axis (z) moment.
    """

    mass: float = non_negative(default=0.0)
    inertia: tuple[float, float, float] = non_negative(default=(0.0, 0.0, 0.0))

    def _normalize(self) -> None:
        value = self.inertia
        if isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_)):
            object.__setattr__(self, "inertia", (0.0, 0.0, value))


@dataclass(frozen=True)
class Damping(Validated):
    """Structural damping of the elastic coordinates (all coefficients >= 0).

    The damping matrix acts on the elastic block only:
    ``D_ff = kelvin_voigt * K_ff + rayleigh_alpha * M_ff + rayleigh_beta * K_ff``.
    Kelvin-Voigt and the stiffness-proportional Rayleigh term have the same form; both are kept
    so a config can say which model it follows. Modal damping ratios are
    ``zeta_i = (kelvin_voigt + rayleigh_beta) omega_i / 2 + rayleigh_alpha / (2 omega_i)``.

    Attributes
    ----------
    kelvin_voigt : float
        eta [s].
    rayleigh_alpha : float
        Mass-proportional coefficient [1/s].
    rayleigh_beta : float
        Stiffness-proportional coefficient [s].
    """

    kelvin_voigt: float = non_negative(default=0.0)
    rayleigh_alpha: float = non_negative(default=0.0)
    rayleigh_beta: float = non_negative(default=0.0)


@dataclass(frozen=True)
class ModalReduction(Validated):
    """Number of reduced coordinates (link modes) kept on a link, per deformation kind (>= 0).

    At least one count must be positive. With the plane element ``outplane`` and ``torsion``
    are ignored; ``axial`` needs ``Discretization.axial``. A count above the free DOFs of that
    kind on the mesh (2 per element for bending, 1 for torsion and axial) is a
    :class:`ConfigError` of :class:`Discretization`, not clipped: a mesh too coarse for these
    defaults (fewer than 3 elements a link) must state its counts.

    The defaults (5 bending modes of each kind, 1 torsion mode, no axial mode) are the fewest
    bending modes with which the Table 5 case tracks the full FE model's tip deflections within
    1 % of their peak over 5 s; ``docs/model_reduction.md`` gives the measured errors by count
    and the cost of each count in fixed-step substeps. Configs that need speed state fewer modes.
    """

    inplane: int = non_negative(default=5)
    outplane: int = non_negative(default=5)
    torsion: int = non_negative(default=1)
    axial: int = non_negative(default=0)

    def _check(self) -> None:
        counts = dataclasses.asdict(self)
        if not any(counts.values()):
            raise ConfigError(
                "must keep at least one mode (all counts are 0)",
                "",
                counts,
                subject=type(self).__name__,
            )


@dataclass(frozen=True)
class Discretization(Validated):
    """Finite-element mesh of each link and optional modal reduction.

    Attributes
    ----------
    element : {"plane", "space"}
        ``"plane"``: plane-frame element, in-plane bending (and axial) only.
        ``"space"``: space-frame element, in- and out-of-plane bending and torsion (and axial).
    elements_per_link : int
        Elements along each link, >= 1, and few enough that the dense FE matrices stay within
        :data:`flexarm_env.limits.MAX_ARRAY_BYTES` (642 space-frame or 1286 plane-frame
        elements).
    axial : bool
        Whether axial DOFs are kept (off by default: the links are near-inextensible and
        axial modes are stiff).
    modes : ModalReduction, pair of ModalReduction, or None
        Modes kept per link: one ``ModalReduction`` for both links, or a list of two (link 1,
        link 2); None for the full FE model. Each count is at most the free DOFs of that kind on
        a clamped link (2 per element for bending, 1 for torsion and axial).
    basis : {"clamped", "coupled"}
        The reduced basis (with ``modes``): ``"clamped"``, each link's lowest clamped modes
        (link 1's with everything outboard lumped at its tip, the arm straight); ``"coupled"``,
        each link's share of the arm's lowest modes over elbow angles
        (:func:`flexarm_env.dynamics.reduction.coupled_basis`), whose frequencies follow the
        full model's away from the straight arm too (``docs/model_reduction.md``).
    """

    element: Literal["plane", "space"] = "space"
    elements_per_link: int = field(default=5, metadata={"ge": 1})
    axial: bool = False
    modes: ModalReduction | tuple[ModalReduction, ModalReduction] | None = None
    basis: Literal["clamped", "coupled"] = "clamped"

    @property
    def link_modes(self) -> tuple[ModalReduction, ModalReduction] | None:
        """The modes kept on link 1 and link 2 (None for the full FE model)."""
        if self.modes is None or isinstance(self.modes, tuple):
            return self.modes
        return (self.modes, self.modes)

    def _check(self) -> None:
        n = self.elements_per_link
        too_large = over_limit(fe_bytes(self.element, n), f"the modal analysis of {n} "
                               f"{self.element}-frame elements a link")
        if too_large:
            raise ConfigError(too_large, "elements_per_link", n)
        if self.modes is None:
            return
        n = self.elements_per_link
        limits = {"inplane": 2 * n, "axial": n}
        if self.element == "space":
            limits.update(outplane=2 * n, torsion=n)
        pair = isinstance(self.modes, tuple)
        for link, modes in enumerate(self.link_modes[:2 if pair else 1]):
            key = f"modes[{link}]" if pair else "modes"
            if modes.axial > 0 and not self.axial:
                raise ConfigError("must be 0 when axial DOFs are off (axial: false)",
                                  f"{key}.axial", modes.axial)
            for kind, limit in limits.items():
                count = getattr(modes, kind)
                if count > limit:
                    raise ConfigError(
                        f"must be <= {limit}, the free {kind} DOFs of a link with "
                        f"elements_per_link = {n}",
                        f"{key}.{kind}",
                        count,
                    )


# --------------------------------------------------------------------------------------------
# Inputs and initial state
# --------------------------------------------------------------------------------------------

# Square-wave switching instants snap to the later half-period when within this many
# half-periods, so sample times such as k * 0.01 s hit the intended half exactly.
_SWITCH_SNAP = 1e-9


@dataclass(frozen=True)
class TorqueProfile(Validated):
    """Open-loop joint torque tau(t) [N m]; zero before `start`.

    Kinds (``s = t - start``):

    - ``"zero"``: 0 (takes no amplitude, period or duration).
    - ``"step"``: `amplitude` for ``s >= 0``.
    - ``"square"``: ``+amplitude`` for the first half of each `period` (required, > 0),
      ``-amplitude`` for the second half.
    - ``"half_sine"``: ``amplitude * sin(pi s / duration)`` on ``0 <= s < duration``
      (`duration` required, > 0), 0 after.

    For ``"step"`` and ``"square"`` an optional `duration` ends the signal at
    ``start + duration``. `period` applies to ``"square"`` only.
    """

    kind: Literal["zero", "step", "square", "half_sine"] = "zero"
    amplitude: float = 0.0
    start: float = 0.0
    period: float | None = positive(default=None)
    duration: float | None = positive(default=None)

    def _check(self) -> None:
        kind = self.kind
        if kind == "zero":
            for name in ("amplitude", "duration"):
                value = getattr(self, name)
                if value:
                    raise ConfigError("must be unset (or 0) for kind 'zero'", name, value)
        if kind != "square" and self.period is not None:
            raise ConfigError(f"applies to kind 'square' only, not {kind!r}", "period", self.period)
        if kind == "square" and self.period is None:
            raise ConfigError("is required (> 0) for kind 'square'", "period", None)
        if kind == "half_sine" and self.duration is None:
            raise ConfigError("is required (> 0) for kind 'half_sine'", "duration", None)

    @overload
    def __call__(self, t: float) -> float: ...

    @overload
    def __call__(self, t: np.ndarray) -> np.ndarray: ...

    def __call__(self, t: float | np.ndarray) -> float | np.ndarray:
        """Torque at time(s) `t` [s]: a float for a scalar, an array of t's shape otherwise."""
        times = np.asarray(t, dtype=float)
        s = times - self.start
        active = s >= 0.0
        if self.duration is not None:
            active &= s < self.duration
        a = self.amplitude
        if self.kind == "step":
            value = np.full_like(s, a)
        elif self.kind == "square":
            half_periods = np.floor(s / (0.5 * self.period) + _SWITCH_SNAP)
            value = np.where(np.mod(half_periods, 2.0) == 0.0, a, -a)
        elif self.kind == "half_sine":
            value = a * np.sin(np.pi * s / self.duration)
        else:
            value = np.zeros_like(s)
        out = np.where(active, value, 0.0)
        out = np.where(np.isnan(times), np.nan, out)
        if isinstance(t, np.ndarray):
            return out
        if out.ndim == 0:
            return float(out)
        return out


@dataclass(frozen=True)
class InitialState(Validated):
    """Initial joint angles [rad] and rates [rad/s]; the links start undeformed and at rest
    relative to their frames."""

    theta: tuple[float, float] = (0.0, 0.0)
    dtheta: tuple[float, float] = (0.0, 0.0)


# --------------------------------------------------------------------------------------------
# The arm
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, kw_only=True)
class ArmConfig(Validated):
    """One physical case of the two-link flexible arm (keyword-only construction).

    Attributes
    ----------
    name, description : str
        Identification (defaults ``"arm"`` and ``""``).
    links : tuple of 2 Link
        Link 1 (from the ground joint) and link 2. Required.
    hubs : tuple of 2 RigidBody
        ``hubs[0]`` at joint 1, riding on link 1; ``hubs[1]`` at joint 2 (the elbow motor),
        riding on link 2. Default: massless.
    payload : RigidBody
        At link 2's tip. Default: massless.
    gravity : tuple of 3 floats
        Gravitational acceleration in the global frame [m/s^2]. Required, no default: the
        paper's vertical arm is ``(0, -9.81, 0)``; a horizontal arm is ``(0, 0, 0)`` or
        ``(0, 0, -9.81)``.
    damping : Damping
        Default: undamped.
    geometric_stiffening : bool
        Keep the links' second-order axial foreshortening, which stiffens a link under the
        axial load of its own rotation, of the frame's acceleration and of gravity
        (:mod:`flexarm_env.dynamics.body`). Default True. False gives the classical linear
        floating-frame model of the paper, accurate at slow link rates only: a link spun near
        its first bending frequency softens and diverges (Kane, Ryan and Banerjee, 1987).
    discretization : Discretization
        Default: 5 space-frame elements a link, no axial DOFs, full FE model.
    torques : tuple of 2 TorqueProfile
        Open-loop joint torques for scenarios. Default: zero.
    initial : InitialState
        Default: both joints at 0 rad, at rest.
    """

    name: str = "arm"
    description: str = ""
    links: tuple[Link, Link]
    hubs: tuple[RigidBody, RigidBody] = (RigidBody(), RigidBody())
    payload: RigidBody = RigidBody()
    gravity: tuple[float, float, float]
    damping: Damping = Damping()
    geometric_stiffening: bool = True
    discretization: Discretization = Discretization()
    torques: tuple[TorqueProfile, TorqueProfile] = (TorqueProfile(), TorqueProfile())
    initial: InitialState = InitialState()

    def replace(self, **changes: Any) -> ArmConfig:
        """Return a validated copy with fields replaced (values may be raw, e.g. mappings).

        Raises
        ------
        ConfigError
            For an unknown field name or an invalid value.
        """
        return replace_validated(self, changes, "")

    def with_discretization(self, **changes: Any) -> ArmConfig:
        """Return a copy with discretization fields replaced.

        Examples
        --------
        >>> cfg.with_discretization(elements_per_link=10, element="plane")  # doctest: +SKIP
        """
        discretization = replace_validated(self.discretization, changes, "discretization")
        return dataclasses.replace(self, discretization=discretization)


# --------------------------------------------------------------------------------------------
# Dictionaries and YAML
# --------------------------------------------------------------------------------------------


def config_from_dict(data: Mapping[str, Any], source: str | None = None) -> ArmConfig:
    """Build and validate an :class:`ArmConfig` from a mapping (e.g. parsed YAML).

    Parameters
    ----------
    data : Mapping
        The YAML layout described in this module's docstring.
    source : str, optional
        Origin of `data` (a file name), named at the start of error messages.

    Returns
    -------
    ArmConfig

    Raises
    ------
    ConfigError
        For any invalid entry; the message names the key path and the value.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(
            "must be a mapping of top-level keys", "", data, source, subject="the configuration"
        )
    try:
        return dataclass_from_mapping(ArmConfig, data, "")
    except ConfigError as exc:
        raise exc.from_source(source) from None


def _to_plain(obj: Any) -> Any:
    if isinstance(obj, Section):
        return {"A": obj.area, "Iy": obj.Iy, "Iz": obj.Iz, "J": obj.J, "Ip": obj.Ip}
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: _to_plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (tuple, list)):
        return [_to_plain(v) for v in obj]
    return obj


def config_to_dict(cfg: ArmConfig) -> dict[str, Any]:
    """Plain, YAML/JSON-serialisable dict of a config; ``config_from_dict`` inverts it.

    Sections are written in explicit form (``A, Iy, Iz, J, Ip``) and inertias as 3-lists, so
    the round trip reproduces `cfg` exactly. Works for any config dataclass of this module.

    Parameters
    ----------
    cfg : ArmConfig

    Returns
    -------
    dict
        Nested dicts, lists, floats, ints, bools, strings and None.
    """
    return _to_plain(cfg)


def load_config(path: str | os.PathLike[str]) -> ArmConfig:
    """Read and validate an :class:`ArmConfig` from a YAML file.

    Parameters
    ----------
    path : str or path-like
        The YAML file.

    Returns
    -------
    ArmConfig

    Raises
    ------
    FileNotFoundError
        If `path` does not exist (the exception names it).
    ConfigError
        If the file is not valid YAML (the message names the file and position), has a
        duplicate key, or describes an invalid configuration (file, key path and value).
    """
    name = os.fspath(path)
    return config_from_dict(read_yaml(name), source=name)


