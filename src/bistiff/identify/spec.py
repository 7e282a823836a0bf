"""The ``[identify]`` table: which parameters to fit, from which recordings, within which bounds.

    [identify]
    recordings = ["rec1.csv", "rec2.csv"]   # fitted (paths relative to the experiment file)
    validate = ["rec3.csv"]                 # held out: simulated with the identified and the nominal values
    free = ["mass", "stiffness", "motor_lag"]          # families (every link / joint) or single ones ("mass2")
    known = {inertia = [0.0453, 0.0492]}    # fixed values (SI): one for all links / joints, or one each
    bounds = {mass = [1.0, 20.0]}           # of the free ones (SI); default 0.2 to 5 times nominal, lag 0.5 ms
                                            # to 100 ms, latency 0 to 50 ms
    noise = {q = 1e-4, theta = 1e-4}        # per channel (rad, rad/s, Nm); else estimated from the residuals
    segment = 50                            # samples per shooting segment
    max_iter = 60
    compiled = true                         # the interval maps as machine code (default: where a C compiler is)
    [identify.bag]                          # recordings that are ROS 2 bags: bistiff.identify.bag

Names are the ``[robustness]`` table's words: ``mass``, ``inertia``, ``com`` (per link), ``stiffness``,
``spring_inertia`` (per joint), ``motor_lag``, ``clutch_latency`` (s). Parameters neither free nor known keep
the experiment's values (the lag and latency: 0).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from bistiff.errors import ConfigError
from bistiff.experiments.experiment import Experiment
from bistiff.experiments.fields import fmt, study_table
from bistiff.identify.bag import BagMapping, bag_mapping, is_bag, read_bag
from bistiff.identify.model import FAMILIES, TIMES
from bistiff.identify.recording import CHANNELS, Recording, read_recording
from bistiff.params import ActuatorKind

__all__ = ["IdentifySpec", "KEYS", "identify_spec", "DEFAULT_BOUNDS", "LATER"]

KEYS = ("recordings", "validate", "free", "known", "bounds", "noise", "segment", "max_iter", "bag", "compiled")
DEFAULT_BOUNDS = {"relative": (0.2, 5.0), "motor_lag": (5e-4, 0.1), "clutch_latency": (0.0, 0.05)}
LATER = ("torque_max",)  # named by the contract; needs the friction clutches in the fit


@dataclass(frozen=True)
class IdentifySpec:
    """The table, read: file paths resolved, names expanded to single parameters (``mass1``, ...)."""

    recordings: tuple[Path, ...]
    validate: tuple[Path, ...] = ()
    free: tuple[str, ...] = ()
    known: dict[str, float] = field(default_factory=dict)
    bounds: dict[str, tuple[float, float]] = field(default_factory=dict)  # of the free ones given in the table

    def bounds_of(self, name: str, nominal: float) -> tuple[float, float]:
        """A free parameter's bounds (SI): the table's, else ``DEFAULT_BOUNDS`` (relative ones times nominal)."""
        if name in self.bounds:
            return self.bounds[name]
        if name in TIMES:
            return DEFAULT_BOUNDS[name]
        lo, hi = DEFAULT_BOUNDS["relative"]
        return lo * nominal, hi * nominal
    noise: dict[str, float] = field(default_factory=dict)  # channel family -> level
    segment: int = 50
    max_iter: int = 60
    bag: BagMapping | None = None  # ``[identify.bag]``: how a ROS 2 bag's topics map to a recording's columns
    compiled: bool | None = None  # the interval maps as machine code; None: where a C compiler is

    @property
    def compiles(self) -> bool:
        """Whether the interval maps are to be compiled (``compiled``, else whether a C compiler is present)."""
        from bistiff.nlp.compiled import has_compiler

        return has_compiler() if self.compiled is None else self.compiled

    def read(self, path: Path, n: int) -> Recording:
        """One recording or held-out recording: a CSV/NPZ table, or a ROS 2 bag through ``bag``."""
        if is_bag(path):
            if self.bag is None:
                raise ConfigError(f"{path.name}: a ROS 2 bag needs the [identify.bag] table (its topics and joints)")
            return read_bag(path, n, self.bag)
        return read_recording(path, n)


def _names(family: str, n: int) -> list[str]:
    return [family] if family in TIMES else [f"{family}{i + 1}" for i in range(n)]


def _expand(key: str, name: str, n: int) -> list[str]:
    """A family or a single parameter's name, as single names; ConfigError for an unknown one."""
    if name in FAMILIES or name in TIMES:
        return _names(name, n)
    base = name.rstrip("0123456789")
    if base in FAMILIES and name != base and 1 <= int(name[len(base):]) <= n:
        return [name]
    if name in LATER:
        raise ConfigError(f"identify.{key}: {name!r}: identifying the friction clutches' capacity is not supported "
                          "yet (the fit runs on ideal clutches)")
    raise ConfigError(f"identify.{key}: {fmt(name)} is not a parameter; name one of {', '.join(FAMILIES + TIMES)} "
                      f"(a family: every link or joint) or a single one such as mass2 (1..{n})")


def _values(key: str, name: str, value, n: int) -> dict[str, float]:
    names = _expand(key, name, n)
    values = value if isinstance(value, list) else [value] * len(names)
    if len(values) != len(names):
        raise ConfigError(f"identify.{key}.{name} has {len(values)} values: give one, or one per link or joint ({n})")
    out = {}
    for nm, v in zip(names, values, strict=True):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or v != v or v in (float("inf"), float("-inf")):
            raise ConfigError(f"identify.{key}.{name} = {fmt(value)}: must be finite numbers")
        if v < 0 or (v == 0 and nm.rstrip("0123456789") in FAMILIES):
            raise ConfigError(f"identify.{key}.{name} = {fmt(value)}: must be > 0 (>= 0 for a time)")
        out[nm] = float(v)
    return out


def _paths(ident: dict, key: str, base: Path) -> tuple[Path, ...]:
    v = ident.get(key, [])
    if not isinstance(v, list) or not all(isinstance(p, str) for p in v):
        raise ConfigError(f"identify.{key} = {fmt(v)}: must be a list of file names")
    return tuple((base / p).resolve() for p in v)


def identify_spec(exp: Experiment) -> IdentifySpec:
    """The experiment's ``[identify]`` table, read and checked; ConfigError if absent or bad."""
    ident = study_table(exp.source, "identify", KEYS, 'recordings = ["rec.csv"], free = ["mass"]')
    if exp.kind is not ActuatorKind.BSA:
        raise ConfigError(f"identify: identifies a bsa robot (its clutches switch the dynamics), not a {exp.kind}")
    n = exp.chain.n
    base = Path(exp.base_dir) if exp.base_dir is not None else Path.cwd()
    recordings = _paths(ident, "recordings", base)
    if not recordings:
        raise ConfigError("identify.recordings: give at least one recording to fit")
    free_raw = ident.get("free", [])
    if not isinstance(free_raw, list) or not free_raw:
        raise ConfigError("identify.free: name the parameters to fit, e.g. free = [\"mass\", \"stiffness\"]")
    free = [nm for name in free_raw for nm in _expand("free", str(name), n)]
    known: dict[str, float] = {}
    for name, v in (ident.get("known") or {}).items():
        known.update(_values("known", name, v, n))
    both = sorted(set(free) & set(known))
    if both:
        raise ConfigError(f"identify: {', '.join(both)} both free and known; a parameter is one or the other")
    bounds: dict[str, tuple[float, float]] = {}  # the given ones (the defaults: ``bounds_of``)
    for name, v in (ident.get("bounds") or {}).items():
        if not (isinstance(v, list) and len(v) == 2):
            raise ConfigError(f"identify.bounds.{name} = {fmt(v)}: must be [lo, hi]")
        for nm in _expand("bounds", name, n):
            if nm not in free:
                raise ConfigError(f"identify.bounds.{name}: {nm} is not free")
            lo, hi = (_values("bounds", name, float(x), n)[nm] if x != 0 else 0.0 for x in v)
            if not lo < hi:
                raise ConfigError(f"identify.bounds.{name} = {fmt(v)}: need lo < hi")
            bounds[nm] = (lo, hi)
    noise = {}
    for ch, v in (ident.get("noise") or {}).items():
        if ch not in CHANNELS:
            raise ConfigError(f"identify.noise.{ch}: not a channel ({', '.join(CHANNELS)})")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
            raise ConfigError(f"identify.noise.{ch} = {fmt(v)}: must be a number > 0")
        noise[ch] = float(v)
    ints = {}
    for key, default in (("segment", 50), ("max_iter", 60)):
        v = ident.get(key, default)
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ConfigError(f"identify.{key} = {fmt(v)}: must be an integer >= 1")
        ints[key] = v
    bag = ident.get("bag")
    if bag is not None and not isinstance(bag, dict):
        raise ConfigError(f"identify.bag = {fmt(bag)}: must be a table ([identify.bag])")
    compiled = ident.get("compiled")
    if compiled is not None and not isinstance(compiled, bool):
        raise ConfigError(f"identify.compiled = {fmt(compiled)}: must be true or false")
    return IdentifySpec(recordings=recordings, validate=_paths(ident, "validate", base), free=tuple(free),
                        known=known, bounds=bounds, noise=noise, bag=None if bag is None else bag_mapping(bag, n),
                        compiled=compiled, **ints)
