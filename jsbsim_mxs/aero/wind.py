"""Moving air for the MXS2: steady wind, a 1-cosine gust and MIL-spec turbulence.

JSBSim's own atmosphere model (FGWinds) does the physics; this module holds what a user writes
(a *spec*), its validation, the drawing of random specs, and the MIL-F-8785C numbers the
turbulence should have. `jsbsim_mxs.flight.sim.Simulator.reset` puts a `Wind` into JSBSim.

A spec is a mapping with any of these keys (NED axes, the direction the air *moves*: with the
aircraft flying north, ``north = -3`` is a 3 m/s headwind and ``down = -1`` a 1 m/s updraft)::

    {"steady": {"north": -3.0, "down": 0.0},                       # m/s
     "gust": {"north": 0.0, "down": -2.0,                          # m/s, peak
              "start": 1.0, "rise": 0.5, "hold": 0.5, "fall": 0.5},  # s
     "turbulence": {"model": "dryden", "severity": "moderate", "height": 30.0}}

`model` is ``"dryden"`` (JSBSim's MIL-STD-1797A discretisation) or ``"tustin"``; `severity` is
``"light"``, ``"moderate"`` or ``"severe"`` (MIL-F-8785C wind speed at 20 ft of 15, 30 and
45 kt); `height` (m, default 30, 3..300) is the height above ground that sets the scale lengths
and intensities of the low-altitude model. Missing keys default to zero / absent.

A randomisation spec has the same shape, with a number (fixed) or ``[low, high]`` (uniform)
for each number, a list of choices for `severity` (``"none"`` allowed) and a `probability` for
the gust and the turbulence (default 1)::

    {"steady": {"north": [-3, 3], "down": [-1, 1]},
     "gust": {"probability": 0.5, "north": 0, "down": [-2, 2], "start": [0.5, 4],
              "rise": [0.3, 1], "hold": [0, 0.5], "fall": [0.3, 1]},
     "turbulence": {"model": "dryden", "severity": ["none", "light", "moderate"]}}
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

KT = 0.514444  # m/s
FT = 0.3048
MODELS = ("dryden", "tustin")
#: severity -> (wind speed at 20 ft (m/s), JSBSim's MIL-F-8785C probability-of-exceedance row).
SEVERITIES = {"light": (15 * KT, 3), "moderate": (30 * KT, 4), "severe": (45 * KT, 6)}
#: JSBSim's atmosphere/turb-type values.
TURB_TYPE = {"dryden": 3, "tustin": 4}
MAX_WIND = 10.0  # m/s per steady component or gust peak: beyond it the 15 m/s manoeuvres lose sense
HEIGHT_RANGE = (3.0, 300.0)  # m: JSBSim clips at 10 ft; the low-altitude model ends at 1000 ft
MAX_TIME = 1000.0  # s


@dataclass(frozen=True)
class Gust:
    north: float
    down: float
    start: float
    rise: float
    hold: float
    fall: float

    @property
    def end(self) -> float:
        return self.start + self.rise + self.hold + self.fall

    def at(self, t: float) -> tuple[float, float]:
        """The gust (north, down) at time t since the start of the episode (as JSBSim's)."""
        e = t - self.start
        if e < 0 or e > self.rise + self.hold + self.fall:
            f = 0.0
        elif e <= self.rise:
            f = (1 - math.cos(math.pi * e / self.rise)) / 2
        elif e <= self.rise + self.hold:
            f = 1.0
        else:
            f = (1 - math.cos(math.pi * (1 - (e - self.rise - self.hold) / self.fall))) / 2
        return self.north * f, self.down * f


@dataclass(frozen=True)
class Turbulence:
    model: str
    severity: str
    height: float = 30.0


@dataclass(frozen=True)
class Wind:
    """Everything the air does in one episode."""

    north: float = 0.0
    down: float = 0.0
    gust: Gust | None = None
    turbulence: Turbulence | None = None

    @property
    def calm(self) -> bool:
        return self.north == 0.0 and self.down == 0.0 and self.gust is None and (
            self.turbulence is None)

    def to_spec(self) -> dict[str, Any]:
        """The plain-dict spec that parse_wind turns back into this Wind."""
        spec: dict[str, Any] = {}
        if self.north or self.down:
            spec["steady"] = {"north": self.north, "down": self.down}
        if self.gust is not None:
            spec["gust"] = dict(vars(self.gust))
        if self.turbulence is not None:
            spec["turbulence"] = dict(vars(self.turbulence))
        return spec


CALM = Wind()


def _fail(where: str, message: str) -> None:
    raise ValueError(f"{where}: {message}")


def _table(value: Any, where: str, keys: tuple[str, ...]) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        _fail(where, f"must be a mapping, got {value!r}")
    unknown = sorted(set(value) - set(keys))
    if unknown:
        _fail(where, f"unknown key {unknown[0]!r}; valid keys: {', '.join(keys)}")
    return value


def _number(value: Any, where: str, lo: float, hi: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        _fail(where, f"must be a number, got {value!r}")
    v = float(value)
    if not (math.isfinite(v) and lo <= v <= hi):
        _fail(where, f"must be a finite number within {lo:g}..{hi:g}, got {value!r}")
    return v


def _choice(value: Any, where: str, options: tuple[str, ...]) -> str:
    if value not in options:
        _fail(where, f"must be one of {', '.join(options)}, got {value!r}")
    return str(value)


_GUST_KEYS = ("north", "down", "start", "rise", "hold", "fall")
_GUST_LIMITS = {"north": (-MAX_WIND, MAX_WIND), "down": (-MAX_WIND, MAX_WIND),
                "start": (0.0, MAX_TIME), "rise": (0.001, MAX_TIME), "hold": (0.0, MAX_TIME),
                "fall": (0.001, MAX_TIME)}
_GUST_DEFAULTS = {"north": 0.0, "down": 0.0, "start": 0.0, "rise": 0.5, "hold": 0.0, "fall": 0.5}


def parse_wind(spec: Any, where: str = "wind") -> Wind:
    """Validate a wind spec (None or {} is calm); errors are one-line ValueErrors."""
    if spec is None or isinstance(spec, Wind):
        return spec or CALM
    spec = _table(spec, where, ("steady", "gust", "turbulence"))
    north = down = 0.0
    gust = turb = None
    if "steady" in spec:
        s = _table(spec["steady"], f"{where}.steady", ("north", "down"))
        north = _number(s.get("north", 0.0), f"{where}.steady.north", -MAX_WIND, MAX_WIND)
        down = _number(s.get("down", 0.0), f"{where}.steady.down", -MAX_WIND, MAX_WIND)
    if "gust" in spec:
        g = _table(spec["gust"], f"{where}.gust", _GUST_KEYS)
        values = {k: _number(g.get(k, _GUST_DEFAULTS[k]), f"{where}.gust.{k}", *_GUST_LIMITS[k])
                  for k in _GUST_KEYS}
        if values["north"] or values["down"]:
            gust = Gust(**values)
    if "turbulence" in spec:
        t = _table(spec["turbulence"], f"{where}.turbulence", ("model", "severity", "height"))
        if "severity" not in t:
            _fail(f"{where}.turbulence", "needs a severity (light, moderate or severe)")
        turb = Turbulence(
            _choice(t.get("model", "dryden"), f"{where}.turbulence.model", MODELS),
            _choice(t["severity"], f"{where}.turbulence.severity", tuple(SEVERITIES)),
            _number(t.get("height", 30.0), f"{where}.turbulence.height", *HEIGHT_RANGE))
    return Wind(north, down, gust, turb)


@dataclass(frozen=True)
class _Range:
    lo: float
    hi: float

    def draw(self, rng: np.random.Generator) -> float:
        return self.lo if self.lo == self.hi else float(rng.uniform(self.lo, self.hi))


def _range(value: Any, where: str, lo: float, hi: float) -> _Range:
    if isinstance(value, (list, tuple)):
        if len(value) != 2:
            _fail(where, f"must be a number or [low, high], got {value!r}")
        a, b = (_number(v, where, lo, hi) for v in value)
        if a > b:
            _fail(where, f"low must not exceed high, got {value!r}")
        return _Range(a, b)
    v = _number(value, where, lo, hi)
    return _Range(v, v)


def _probability(table: Mapping[str, Any], where: str) -> float:
    return _number(table.get("probability", 1.0), f"{where}.probability", 0.0, 1.0)


class WindRanges:
    """Random winds: `draw(rng)` gives one `Wind` per episode from a randomisation spec.

    Numbers are drawn in a fixed order (steady north, down; gust draw, its six numbers;
    turbulence draw, severity) and only for the parts the spec has, so a seeded generator
    reproduces the same sequence of winds.
    """

    def __init__(self, spec: Any, where: str = "wind_randomisation") -> None:
        spec = _table(spec, where, ("steady", "gust", "turbulence"))
        self.spec = spec
        self.steady = None
        if "steady" in spec:
            s = _table(spec["steady"], f"{where}.steady", ("north", "down"))
            self.steady = tuple(_range(s.get(k, 0.0), f"{where}.steady.{k}", -MAX_WIND, MAX_WIND)
                                for k in ("north", "down"))
        self.gust = None
        if "gust" in spec:
            g = _table(spec["gust"], f"{where}.gust", ("probability", *_GUST_KEYS))
            self.gust_p = _probability(g, f"{where}.gust")
            self.gust = tuple(_range(g.get(k, _GUST_DEFAULTS[k]), f"{where}.gust.{k}",
                                     *_GUST_LIMITS[k]) for k in _GUST_KEYS)
        self.turb = None
        if "turbulence" in spec:
            t = _table(spec["turbulence"], f"{where}.turbulence",
                       ("probability", "model", "severity", "height"))
            self.turb_p = _probability(t, f"{where}.turbulence")
            model = _choice(t.get("model", "dryden"), f"{where}.turbulence.model", MODELS)
            sev = t.get("severity")
            choices = tuple(sev) if isinstance(sev, (list, tuple)) else (sev,)
            if not choices:
                _fail(f"{where}.turbulence.severity", "must name at least one severity")
            for c in choices:
                _choice(c, f"{where}.turbulence.severity", ("none", *SEVERITIES))
            height = _range(t.get("height", 30.0), f"{where}.turbulence.height", *HEIGHT_RANGE)
            self.turb = (model, choices, height)

    def draw(self, rng: np.random.Generator) -> Wind:
        north = down = 0.0
        if self.steady is not None:
            north, down = (r.draw(rng) for r in self.steady)
        gust = None
        if self.gust is not None and rng.random() < self.gust_p:
            values = [r.draw(rng) for r in self.gust]
            if values[0] or values[1]:
                gust = Gust(*values)
        turb = None
        if self.turb is not None and rng.random() < self.turb_p:
            model, choices, height = self.turb
            severity = choices[int(rng.integers(len(choices)))]
            h = height.draw(rng)
            if severity != "none":
                turb = Turbulence(model, severity, h)
        return Wind(north, down, gust, turb)


def milspec_low_altitude(severity: str, height_m: float) -> dict[str, float]:
    """MIL-F-8785C low-altitude turbulence (below 1000 ft): intensities and scale lengths.

    sigma_w = 0.1 W20, sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4,
    L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2, with h in ft (clipped at 10 ft).
    """
    h = max(height_m / FT, 10.0)
    w20 = SEVERITIES[severity][0]
    f = 0.177 + 0.000823 * h
    sigma_w = 0.1 * w20
    return {"sigma_u": sigma_w / f**0.4, "sigma_v": sigma_w / f**0.4, "sigma_w": sigma_w,
            "L_u": h / f**1.2 * FT, "L_w": h * FT}
