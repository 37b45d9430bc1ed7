"""The wind-tunnel fits file: loading and validation.

The fits file (TOML, `aircraft/mxs2/mxs2_fits.toml` by default) is the single source of the
aircraft: every coefficient and constant of the published MXS2 longitudinal model and, in the
optional `[lateral]` table, the lateral-directional model fitted by `jsbsim-mxs fit-lateral`
(without it the aircraft is the longitudinal-only one). Loading checks
it against `SCHEMA` strictly, because a silently ignored typo would produce a different aircraft:
missing, unknown or mistyped keys, non-finite numbers and coefficient lists of the wrong length all
raise `FitsError` naming the file and the key.
"""

from __future__ import annotations

import hashlib
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ELEVATOR_MODES = ("published", "clamped")

# Section -> keys. Every key is a finite number unless listed in the special tables below.
SCHEMA: dict[str, tuple[str, ...]] = {
    "mass": ("mass_kg", "ixx_kgm2", "iyy_kgm2", "izz_kgm2"),
    "geometry": (
        "wing_area_m2", "wing_chord_m", "tail_area_m2", "tail_chord_m", "tail_arm_m",
        "ref_point_forward_of_cg_m", "downwash_aspect_ratio", "tail_setting_deg",
    ),
    "environment": ("air_density_kgm3", "gravity_mps2"),
    "smooth_step": ("default_sharpness",),
    "wing_lift": (
        "cl0", "cla", "alpha_pos_stall_rad", "alpha_neg_stall_rad", "stall_sharpness",
        "decay_sharpness", "alpha_pos_decay_deg", "alpha_neg_decay_deg", "pos_post_stall_offset",
        "neg_post_stall_offset", "flat_plate_slope", "reversal_deg", "reversal_sharpness",
    ),
    "wing_drag": ("cd0", "cda", "alpha0_rad", "blend_deg", "blend_sharpness", "flat_plate_cd"),
    "tail_lift": (
        "slope", "linear_deg", "plateau", "plateau_end_deg", "post_stall_offset",
        "post_stall_slope", "reversal_deg", "reversal_sharpness",
    ),
    "tail_drag": (
        "inner_deg", "inner_sharpness", "inner_gain", "inner_half", "middle_deg",
        "middle_sharpness", "middle_gain", "middle_offset", "outer_deg", "outer_sharpness",
        "flat_plate_cd", "minimum_cd",
    ),
    "elevator": (
        "cubic", "published_airspeed_mps", "clamp_min_mps", "clamp_max_mps", "limit_deg",
    ),
    "thrust": ("poly",),
}
#: The optional lateral-directional table (see `jsbsim_mxs.lateral` for what each key means).
LATERAL = "lateral"
LATERAL_KEYS: tuple[str, ...] = (
    "span_m", "control_speed_ref_mps", "control_speed_min_mps",
    "control_speed_max_mps", "aileron_limit_deg", "rudder_limit_deg",
    "fin_slope", "fin_stall_deg", "fin_stall_sharpness", "fin_flat_plate", "fin_arm_m",
    "fin_height_m", "fin_wake_loss", "flow_reversal_sharpness", "rudder_tau", "rudder_speed_gain",
    "cy_slender", "cy_crossflow", "cl_slender", "cl_crossflow", "cn_slender", "cn_crossflow",
    "aileron_cl", "aileron_saturation_deg", "aileron_saturation_sharpness",
    "aileron_stalled_fraction", "aileron_speed_gain", "aileron_cy", "aileron_cy_alpha",
    "aileron_cn", "aileron_cn_alpha",
    "cyp", "cyr", "clp", "clr", "cnp", "cnr",
)
OPTIONAL_SCHEMA: dict[str, tuple[str, ...]] = {LATERAL: LATERAL_KEYS}
LISTS = {("elevator", "cubic"): 21, ("thrust", "poly"): 6}
TOP_LEVEL = ("schema_version", "name", "description", "elevator_airspeed_mode", "trim")
TRIM_KEYS = ("airspeed_mps", "alpha_deg", "elevator_deg", "throttle")
POSITIVE = {
    ("mass", "mass_kg"), ("mass", "ixx_kgm2"), ("mass", "iyy_kgm2"), ("mass", "izz_kgm2"),
    ("geometry", "wing_area_m2"), ("geometry", "wing_chord_m"), ("geometry", "tail_area_m2"),
    ("geometry", "tail_chord_m"), ("geometry", "downwash_aspect_ratio"),
    ("environment", "air_density_kgm3"), ("environment", "gravity_mps2"),
    *((LATERAL, k) for k in (
        "span_m", "control_speed_ref_mps", "control_speed_min_mps", "control_speed_max_mps",
        "aileron_limit_deg", "rudder_limit_deg", "fin_slope", "fin_stall_deg",
        "fin_stall_sharpness", "fin_flat_plate", "fin_arm_m", "flow_reversal_sharpness",
        "rudder_tau", "aileron_cl", "aileron_saturation_deg", "aileron_saturation_sharpness")),
}


class FitsError(ValueError):
    """A fits file that cannot be used; the message names the file and the key."""


class Section:
    """Read-only attribute view of one table of the fits file."""

    def __init__(self, name: str, values: dict[str, Any]) -> None:
        object.__setattr__(self, "_name", name)
        object.__setattr__(self, "_values", dict(values))

    def __getattr__(self, key: str) -> Any:
        try:
            return self._values[key]
        except KeyError:
            raise AttributeError(f"fits section [{self._name}] has no key {key!r}") from None

    def __setattr__(self, key: str, value: Any) -> None:
        raise AttributeError("fits sections are read-only")

    def as_dict(self) -> dict[str, Any]:
        return dict(self._values)


@dataclass(frozen=True)
class TrimPoint:
    airspeed_mps: float
    alpha_deg: float
    elevator_deg: float
    throttle: float


@dataclass(frozen=True)
class Fits:
    """A validated fits file. Sections are attributes: `fits.wing_lift.cl0`."""

    path: Path
    sha256: str
    name: str
    description: str
    elevator_airspeed_mode: str
    sections: dict[str, Section]
    trim: tuple[TrimPoint, ...]

    def __getattr__(self, key: str) -> Section:
        sections = object.__getattribute__(self, "sections")
        if key in sections:
            return sections[key]
        raise AttributeError(key)

    @property
    def has_lateral(self) -> bool:
        """Whether the file holds the lateral-directional model (else: longitudinal only)."""
        return LATERAL in self.sections

    def without_lateral(self) -> Fits:
        """The same fits without the lateral table: the longitudinal-only aircraft."""
        sections = {k: v for k, v in self.sections.items() if k != LATERAL}
        return Fits(self.path, self.sha256, self.name, self.description,
                    self.elevator_airspeed_mode, sections, self.trim)

    def with_mode(self, mode: str) -> Fits:
        """The same fits with another elevator-airspeed mode (a different aircraft)."""
        if mode not in ELEVATOR_MODES:
            raise FitsError(f"elevator_airspeed_mode must be one of {ELEVATOR_MODES}, got {mode!r}")
        return Fits(self.path, self.sha256, self.name, self.description, mode, self.sections,
                    self.trim)

    def published_trim(self, airspeed_mps: float) -> TrimPoint:
        for point in self.trim:
            if math.isclose(point.airspeed_mps, airspeed_mps, abs_tol=1e-9):
                return point
        speeds = ", ".join(f"{p.airspeed_mps:g}" for p in self.trim)
        raise FitsError(f"{self.path}: no published trim at {airspeed_mps:g} m/s (have {speeds})")


def default_fits_path() -> Path:
    from .paths import aircraft_dir

    return aircraft_dir() / "mxs2_fits.toml"


def _number(file: Path, key: str, value: Any) -> float:
    # bool is an int subclass in Python; `true` is never a coefficient.
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise FitsError(f"{file}: {key} must be a number, got {type(value).__name__} {value!r}")
    if not math.isfinite(value):
        raise FitsError(f"{file}: {key} must be finite, got {value!r}")
    return float(value)


def _check_keys(file: Path, where: str, got: dict[str, Any], expected: tuple[str, ...]) -> None:
    missing = [k for k in expected if k not in got]
    unknown = [k for k in got if k not in expected]
    if missing:
        raise FitsError(f"{file}: missing key {where}{missing[0]}")
    if unknown:
        raise FitsError(f"{file}: unknown key {where}{unknown[0]} (expected one of "
                        f"{', '.join(expected)})")


def load_fits(path: str | Path | None = None) -> Fits:
    """Read and validate a fits file (default: the bundled MXS2 fits)."""
    file = Path(path) if path is not None else default_fits_path()
    try:
        raw_bytes = file.read_bytes()
    except OSError as exc:
        raise FitsError(f"{file}: cannot read fits file ({exc.strerror})") from None
    try:
        doc = tomllib.loads(raw_bytes.decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise FitsError(f"{file}: not valid TOML ({exc})") from None

    _check_keys(file, "", {k: v for k, v in doc.items()
                           if k not in SCHEMA and k not in OPTIONAL_SCHEMA}, TOP_LEVEL)
    if doc["schema_version"] != 1:
        raise FitsError(f"{file}: schema_version must be 1, got {doc['schema_version']!r}")
    for key in ("name", "description"):
        if not isinstance(doc[key], str) or not doc[key]:
            raise FitsError(f"{file}: {key} must be a non-empty string")
    mode = doc["elevator_airspeed_mode"]
    if mode not in ELEVATOR_MODES:
        raise FitsError(f"{file}: elevator_airspeed_mode must be one of "
                        f"{', '.join(ELEVATOR_MODES)}, got {mode!r}")

    sections: dict[str, Section] = {}
    tables = dict(SCHEMA)
    tables.update({k: v for k, v in OPTIONAL_SCHEMA.items() if k in doc})
    for name, keys in tables.items():
        table = doc.get(name)
        if not isinstance(table, dict):
            raise FitsError(f"{file}: missing table [{name}]")
        _check_keys(file, f"{name}.", table, keys)
        values: dict[str, Any] = {}
        for key in keys:
            full = f"{name}.{key}"
            if (name, key) in LISTS:
                items = table[key]
                length = LISTS[(name, key)]
                if not isinstance(items, list) or len(items) != length:
                    got = len(items) if isinstance(items, list) else type(items).__name__
                    raise FitsError(f"{file}: {full} must be a list of {length} numbers, got {got}")
                values[key] = tuple(_number(file, f"{full}[{i}]", v) for i, v in enumerate(items))
            else:
                values[key] = _number(file, full, table[key])
                if (name, key) in POSITIVE and values[key] <= 0:
                    raise FitsError(f"{file}: {full} must be positive, got {values[key]!r}")
        sections[name] = Section(name, values)

    lo, hi = sections["elevator"].clamp_min_mps, sections["elevator"].clamp_max_mps
    if not 0 < lo < hi:
        raise FitsError(f"{file}: elevator.clamp_min_mps must be below clamp_max_mps and positive")

    if LATERAL in sections:
        lat = sections[LATERAL]
        if not lat.control_speed_min_mps < lat.control_speed_ref_mps < lat.control_speed_max_mps:
            raise FitsError(f"{file}: lateral.control_speed_min_mps < control_speed_ref_mps < "
                            "control_speed_max_mps must hold")
        for key in ("fin_stall_deg", "aileron_saturation_deg", "aileron_limit_deg",
                    "rudder_limit_deg"):
            if getattr(lat, key) >= 90.0:
                raise FitsError(f"{file}: lateral.{key} must be below 90 deg, got "
                                f"{getattr(lat, key)!r}")
        for key in ("fin_wake_loss", "aileron_stalled_fraction"):
            if not 0.0 <= getattr(lat, key) <= 1.0:
                raise FitsError(f"{file}: lateral.{key} must be within 0..1, got "
                                f"{getattr(lat, key)!r}")

    trims = doc["trim"]
    if not isinstance(trims, list) or not trims:
        raise FitsError(f"{file}: trim must be one or more [[trim]] tables")
    points = []
    for i, row in enumerate(trims):
        if not isinstance(row, dict):
            raise FitsError(f"{file}: trim[{i}] must be a table")
        _check_keys(file, f"trim[{i}].", row, TRIM_KEYS)
        points.append(TrimPoint(*(_number(file, f"trim[{i}].{k}", row[k]) for k in TRIM_KEYS)))

    return Fits(
        path=file,
        sha256=hashlib.sha256(raw_bytes).hexdigest(),
        name=doc["name"],
        description=doc["description"],
        elevator_airspeed_mode=mode,
        sections=sections,
        trim=tuple(points),
    )
