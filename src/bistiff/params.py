"""Model parameters as frozen, validated dataclasses in SI units.

Every field is validated on construction; an invalid value raises ``ValueError`` whose message names the
field, the value and what is allowed (e.g. ``links[1].mass = -4.6: must be > 0 kg``).

Defaults are the paper's Table III plus the documented assumptions for what the paper leaves open
(see the README's assumption table): K = 100 Nm/rad, centre of mass at mid-link, g = 9.81 m/s^2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from enum import StrEnum
from typing import Any

__all__ = [
    "ActuatorKind",
    "LinkParams",
    "ChainParams",
    "BsaParams",
    "VsaParams",
    "SeaParams",
    "ClutchParams",
    "RigidParams",
    "DesignSpace",
    "PAPER_STIFFNESS",
    "PAPER_SPRING_INERTIA",
    "DURATION_RTOL",
    "MAX_LINKS",
    "paper_chain",
    "paper_bsa",
    "paper_vsa",
    "paper_sea",
    "as_dict",
    "check_number",
]


class ActuatorKind(StrEnum):
    """The actuator kinds, as experiment files and summaries name them (a ``str``: ``kind == "bsa"`` holds).

    ``BSA_FRICTION`` is the BSA on smoothed friction clutches of the friction-model plan.
    """

    BSA = "bsa"
    VSA = "vsa"
    SEA = "sea"
    RIGID = "rigid"
    BSA_FRICTION = "bsa_friction"

    def __repr__(self) -> str:
        return repr(self.value)  # messages show the file's spelling: actuator.kind = 'vsa'


PAPER_STIFFNESS = 100.0  # Nm/rad, K per joint: not printed in the paper (assumed; the VSA's upper bound)
PAPER_SPRING_INERTIA = 0.001  # kg m^2, J_s per joint (Table III)
ENGAGE_READINGS = ("with_release", "after_release")  # ClutchParams.engage
MAX_LINKS = 32  # links of a chain (README: what bistiff builds)
DURATION_RTOL = 1e-9  # relative tolerance of "stage durations sum to t_f", everywhere


def check_number(owner: str, name: str, value: float, *, low: float | None = None, strict: bool = True,
                 high: float | None = None, unit: str = "") -> None:
    """Raise ValueError naming ``owner.name`` unless ``value`` is a finite real within the bounds."""
    label = f"{owner}.{name}" if owner else name
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{label} = {value!r}: must be a number")
    if not math.isfinite(value):
        raise ValueError(f"{label} = {value}: must be finite")
    unit_s = f" {unit}" if unit else ""
    shown = f"{value:g}"
    if low is not None:
        if strict and not value > low:
            raise ValueError(f"{label} = {shown}: must be > {low:g}{unit_s}")
        if not strict and not value >= low:
            raise ValueError(f"{label} = {shown}: must be >= {low:g}{unit_s}")
    if high is not None and not value <= high:
        raise ValueError(f"{label} = {shown}: must be <= {high:g}{unit_s}")


@dataclass(frozen=True, kw_only=True)
class LinkParams:
    """One rigid link of a planar serial chain."""

    mass: float  # kg
    length: float  # m, joint-to-joint (or joint-to-TCP for the last link)
    inertia: float  # kg m^2, about the link's centre of mass, out of the plane
    com: float | None = None  # m, distance of the centre of mass from the proximal joint; None = length / 2
    label: str = "link"

    def __post_init__(self) -> None:
        # upper bounds: what a robot link can be (far beyond them the integrator and Ipopt only see round-off)
        check_number(self.label, "mass", self.mass, low=0.0, high=1e4, unit="kg")
        check_number(self.label, "length", self.length, low=0.0, high=100.0, unit="m")
        check_number(self.label, "inertia", self.inertia, low=0.0, strict=False, high=1e4, unit="kg m^2")
        if self.com is not None:
            check_number(self.label, "com", self.com, low=0.0, strict=False, high=self.length, unit="m")
        if self.inertia == 0 and self.com_distance == 0:
            raise ValueError(f"{self.label}.inertia = 0 with com = 0: the joint would carry no inertia (M(q) "
                             "singular); give inertia > 0 or com > 0")

    @property
    def com_distance(self) -> float:
        """Distance from the proximal joint to the centre of mass, m."""
        return self.length / 2 if self.com is None else float(self.com)


@dataclass(frozen=True, kw_only=True)
class ChainParams:
    """A planar serial chain of revolute joints hanging in gravity (q = 0: straight down)."""

    links: tuple[LinkParams, ...]
    gravity: float = 9.81  # m/s^2, in the plane of motion, pointing down (at most 100)

    def __post_init__(self) -> None:
        if not isinstance(self.links, (tuple, list)) or not all(isinstance(lk, LinkParams) for lk in self.links):
            raise TypeError(f"links: expected a tuple of LinkParams, got {type(self.links).__name__} "
                            f"{self.links!r:.40}")
        if len(self.links) < 1:
            raise ValueError("links = []: a chain needs at least one link")
        if len(self.links) > MAX_LINKS:
            raise ValueError(f"links: {len(self.links)} links; bistiff models chains of at most {MAX_LINKS} (the "
                             "model of one clutch mode grows with n^3: 7e4 operations at 32 links, 2.5 s to build)")
        relabelled = tuple(
            link if link.label == f"links[{i}]" else LinkParams(
                mass=link.mass, length=link.length, inertia=link.inertia, com=link.com, label=f"links[{i}]")
            for i, link in enumerate(self.links))
        object.__setattr__(self, "links", relabelled)
        check_number("", "gravity", self.gravity, low=0.0, strict=False, high=100.0, unit="m/s^2")

    @property
    def n(self) -> int:
        """Number of joints (= links)."""
        return len(self.links)


def _per_joint(owner: str, name: str, values: tuple[float, ...], n: int | None, **bounds: Any) -> tuple[float, ...]:
    if not isinstance(values, (tuple, list)):
        raise ValueError(f"{owner}.{name} = {values!r}: must be a tuple, one value per joint")
    vals = tuple(values)
    if n is not None and len(vals) != n:
        raise ValueError(f"{owner}.{name} has {len(vals)} entries: must have one per joint ({n})")
    for i, v in enumerate(vals):
        check_number(owner, f"{name}[{i}]", v, **bounds)
    return tuple(float(v) for v in vals)


@dataclass(frozen=True, kw_only=True)
class BsaParams:
    """Bi-stiffness actuators, one per joint: motor -> spring (K) -> spring inertia J_s -> clutch."""

    stiffness: tuple[float, ...]  # Nm/rad, K_i
    spring_inertia: tuple[float, ...]  # kg m^2, J_s,i
    motor_velocity_max: float = 2.0  # rad/s, |dtheta_i| bound

    def __post_init__(self) -> None:
        n = len(self.stiffness)
        object.__setattr__(self, "stiffness",
                           _per_joint("bsa", "stiffness", self.stiffness, None, low=0.0, high=1e7, unit="Nm/rad"))
        object.__setattr__(self, "spring_inertia",
                           _per_joint("bsa", "spring_inertia", self.spring_inertia, n, low=0.0, high=1e3,
                                      unit="kg m^2"))
        check_number("bsa", "motor_velocity_max", self.motor_velocity_max, low=0.0, high=1e4, unit="rad/s")


@dataclass(frozen=True, kw_only=True)
class SeaParams:
    """Series elastic actuators with fixed stiffness, always coupled to the link."""

    stiffness: tuple[float, ...]  # Nm/rad
    motor_velocity_max: float = 2.0  # rad/s

    def __post_init__(self) -> None:
        object.__setattr__(self, "stiffness",
                           _per_joint("sea", "stiffness", self.stiffness, None, low=0.0, high=1e7, unit="Nm/rad"))
        check_number("sea", "motor_velocity_max", self.motor_velocity_max, low=0.0, high=1e4, unit="rad/s")


@dataclass(frozen=True, kw_only=True)
class VsaParams:
    """Variable stiffness actuators: motor position and stiffness are both velocity-controlled."""

    stiffness_min: float = 0.0  # Nm/rad
    stiffness_max: float = 100.0  # Nm/rad
    stiffness_rate_max: float = 650.0  # Nm/(rad s)
    motor_velocity_max: float = 2.0  # rad/s

    def __post_init__(self) -> None:
        check_number("vsa", "stiffness_min", self.stiffness_min, low=0.0, strict=False, unit="Nm/rad")
        check_number("vsa", "stiffness_max", self.stiffness_max, low=self.stiffness_min, unit="Nm/rad")
        check_number("vsa", "stiffness_rate_max", self.stiffness_rate_max, low=0.0, unit="Nm/(rad s)")
        check_number("vsa", "motor_velocity_max", self.motor_velocity_max, low=0.0, unit="rad/s")


@dataclass(frozen=True, kw_only=True)
class RigidParams:
    """A rigid velocity source per joint (the baseline without elasticity)."""

    motor_velocity_max: float = 2.0  # rad/s, |dq_i| bound

    def __post_init__(self) -> None:
        check_number("rigid", "motor_velocity_max", self.motor_velocity_max, low=0.0, unit="rad/s")


DESIGN_KEYS = ("stiffness", "spring_inertia")  # DesignSpace's fields, the [design] table's keys
_DESIGN_UNITS = {"stiffness": "Nm/rad", "spring_inertia": "kg m^2"}
_DESIGN_HIGH = {"stiffness": 1e7, "spring_inertia": 1e3}  # BsaParams' ranges


@dataclass(frozen=True, kw_only=True)
class DesignSpace:
    """Actuator parameters the optimiser chooses with the motion (``bistiff.design``).

    Each is ``(lo, hi)`` for every joint (``lo == hi`` pins it), or None: fixed at the actuator's value.
    ``stiffness``: K_i of a BSA or an SEA (Nm/rad); ``spring_inertia``: J_s,i of a BSA (kg m^2). The
    optimiser works on their logarithms (one scale for 20-400 Nm/rad and 1e-4-1e-2 kg m^2).
    """

    stiffness: tuple[float, float] | None = None
    spring_inertia: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        for key in DESIGN_KEYS:
            v = getattr(self, key)
            if v is None:
                continue
            if not isinstance(v, (tuple, list)) or len(v) != 2:
                raise ValueError(f"design.{key} = {v!r}: must be [lo, hi]")
            for i, x in enumerate(v):
                check_number("design", f"{key}[{i}]", x, low=0.0, high=_DESIGN_HIGH[key], unit=_DESIGN_UNITS[key])
            if not v[0] <= v[1]:
                raise ValueError(f"design.{key} = [{v[0]:g}, {v[1]:g}]: lo must be <= hi")
            object.__setattr__(self, key, (float(v[0]), float(v[1])))

    @property
    def keys(self) -> tuple[str, ...]:
        """The parameters that are designed, in ``DESIGN_KEYS`` order."""
        return tuple(k for k in DESIGN_KEYS if getattr(self, k) is not None)


@dataclass(frozen=True, kw_only=True)
class ClutchParams:
    """Friction-disc clutches of the switch-and-hold mechanism (Section II-E)."""

    torque_max: float = 30.0  # Nm, M_max: capacity when fully engaged
    t_separate: float = 0.02  # s, ramp from M_max down to 0
    t_connect: float = 0.02  # s, ramp from 0 up to M_max
    # when the engaging clutch's ramp starts at a switch: together with the releasing one's ("with_release",
    # the reading the paper's 2.7 m/s supports) or once the release is complete ("after_release")
    engage: str = "with_release"

    def __post_init__(self) -> None:
        if self.engage not in ENGAGE_READINGS:
            raise ValueError(f"clutch.engage = {self.engage!r}: must be one of {', '.join(ENGAGE_READINGS)}")
        check_number("clutch", "torque_max", self.torque_max, low=0.0, unit="Nm")
        check_number("clutch", "t_separate", self.t_separate, low=0.0, strict=False, unit="s")
        check_number("clutch", "t_connect", self.t_connect, low=0.0, strict=False, unit="s")


def paper_chain(*, gravity: float | None = None) -> ChainParams:
    """The double pendulum of Table III (centres of mass at mid-link.

    An assumption); ``gravity`` in m/s^2 (default: ChainParams' 9.81).
    """
    links = (LinkParams(mass=5.0, length=0.34, inertia=0.0453), LinkParams(mass=4.6, length=0.34, inertia=0.0492))
    return ChainParams(links=links) if gravity is None else ChainParams(links=links, gravity=gravity)


def paper_bsa(*, stiffness: float = PAPER_STIFFNESS) -> BsaParams:
    """Two BSAs: J_s = 0.001 kg m^2 (Table III), K = 100 Nm/rad (assumed: not printed)."""
    return BsaParams(stiffness=(stiffness, stiffness), spring_inertia=(PAPER_SPRING_INERTIA,) * 2)


def paper_vsa() -> VsaParams:
    """Two VSAs: K in [0, 100] Nm/rad, |dK| <= 650 Nm/(rad s) (Section III-C)."""
    return VsaParams()


def paper_sea(*, stiffness: float = PAPER_STIFFNESS) -> SeaParams:
    """Two SEAs with the BSA's default stiffness."""
    return SeaParams(stiffness=(stiffness, stiffness))


def as_dict(obj: Any) -> dict:
    """Plain-data view of a parameter dataclass (for summary.json)."""
    out = {}
    for f in fields(obj):
        v = getattr(obj, f.name)
        if isinstance(v, tuple) and v and hasattr(v[0], "__dataclass_fields__"):
            out[f.name] = [as_dict(x) for x in v]
        elif isinstance(v, tuple):
            out[f.name] = list(v)
        else:
            out[f.name] = v
    return out

