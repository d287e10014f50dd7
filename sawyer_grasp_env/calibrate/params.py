"""The simulator's uncertain physical parameters: their bounds and priors, and fitted values.

The parameters a calibration fits (``sawyer-grasp calibrate``) are guesses from datasheets until
real trials say otherwise: the pads' friction, the fingers' grip force, the pads' contact patch
(the torsion law's radius), the object's mass, and the AR tag's calibration error (position per
table axis and yaw). Each has bounds and a weak prior in :class:`ParameterSpace`; a fit writes a
``sim-params.yaml`` (:class:`SimParams`), which :meth:`SimParams.apply` turns into a
:class:`sawyer_grasp_env.sim.SimConfig`.

Numpy and PyYAML only: nothing here imports the simulator.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from sawyer_grasp_common.errors import InputError

if TYPE_CHECKING:
    from sawyer_grasp_env.sim.config import SimConfig

SCHEMA = "sawyer-grasp/sim-params"
VERSION = 1


@dataclass(frozen=True)
class Parameter:
    """One uncertain parameter.

    Attributes
    ----------
    name : str
        Its key in ``sim-params.yaml`` (:data:`NAMES`).
    lower, upper : float
        Bounds, in the parameter's unit (``unit``).
    prior_median : float
        The datasheet guess, the prior's centre: the simulator's default.
    prior_log_sd : float or None
        The prior's spread: a log-normal of this standard deviation in log space (a factor of
        ``exp(sd)`` either way is one standard deviation); None for a flat prior within the
        bounds (the calibration noise, which may be zero).
    unit : str
    """

    name: str
    lower: float
    upper: float
    prior_median: float
    prior_log_sd: float | None
    unit: str

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lower) and math.isfinite(self.upper)) or not (
            0 <= self.lower < self.upper
        ):
            raise InputError(
                f"{self.name}: bounds must be finite with 0 <= lower < upper, "
                f"got {self.lower!r}, {self.upper!r}"
            )
        if not self.lower <= self.prior_median <= self.upper:
            raise InputError(
                f"{self.name}: the prior's median {self.prior_median!r} is outside its bounds "
                f"[{self.lower}, {self.upper}]"
            )
        if self.prior_log_sd is not None and not self.prior_log_sd > 0:
            raise InputError(f"{self.name}: prior_log_sd must be > 0, got {self.prior_log_sd!r}")

    def log_prior(self, value: float) -> float:
        """The prior's log density at ``value`` up to a constant (0 for a flat prior)."""
        if self.prior_log_sd is None:
            return 0.0
        z = (math.log(max(value, 1e-12)) - math.log(self.prior_median)) / self.prior_log_sd
        return -0.5 * z * z


#: The parameters a calibration can fit, in order, with the simulator's defaults as the priors'
#: centres (:class:`sawyer_grasp_env.sim.config.SimConfig`, ContactPhysics): friction 0.5,
#: grip force 20 N (the URDF's effort limit), a 5 mm patch, 0.25 kg (the handout), and the
#: report's calibration noise of 3 mm and 2 degrees.
DEFAULT_PARAMETERS: tuple[Parameter, ...] = (
    Parameter("friction", 0.15, 1.5, 0.5, 0.5, ""),
    Parameter("grip_force", 5.0, 40.0, 20.0, 0.35, "N"),
    Parameter("pad_patch_radius", 0.0005, 0.015, 0.005, 0.7, "m"),
    Parameter("object_mass", 0.03, 1.0, 0.25, 0.7, "kg"),
    Parameter("pose_noise", 0.0, 0.02, 0.003, None, "m"),
    Parameter("yaw_noise", 0.0, math.radians(12.0), math.radians(2.0), None, "rad"),
)
NAMES: tuple[str, ...] = tuple(p.name for p in DEFAULT_PARAMETERS)


@dataclass(frozen=True)
class ParameterSpace:
    """The parameters a fit varies (the rest are held at their prior medians).

    Attributes
    ----------
    parameters : tuple of Parameter
        Every parameter, each with its bounds and prior.
    fit : tuple of str
        The names varied by the fit, a subset of ``parameters``' names.
    """

    parameters: tuple[Parameter, ...] = DEFAULT_PARAMETERS
    fit: tuple[str, ...] = NAMES

    def __post_init__(self) -> None:
        names = [p.name for p in self.parameters]
        unknown = [n for n in self.fit if n not in names]
        if unknown or not self.fit or len(set(self.fit)) != len(self.fit):
            raise InputError(
                f"the parameters to fit must be distinct names among {', '.join(names)}; "
                f"got {', '.join(self.fit) or 'none'}"
            )

    @property
    def varied(self) -> tuple[Parameter, ...]:
        """The fitted parameters, in ``fit``'s order."""
        by_name = {p.name: p for p in self.parameters}
        return tuple(by_name[n] for n in self.fit)

    @property
    def lower(self) -> np.ndarray:
        """(d,) float: the fitted parameters' lower bounds."""
        return np.array([p.lower for p in self.varied])

    @property
    def upper(self) -> np.ndarray:
        """(d,) float: the fitted parameters' upper bounds."""
        return np.array([p.upper for p in self.varied])

    @property
    def centre(self) -> np.ndarray:
        """(d,) float: the fitted parameters' prior medians."""
        return np.array([p.prior_median for p in self.varied])

    def values(self, theta: np.ndarray) -> dict[str, float]:
        """Every parameter's value: ``theta`` (d,) for the fitted ones, the prior medians for
        the rest."""
        out = {p.name: p.prior_median for p in self.parameters}
        out.update({n: float(v) for n, v in zip(self.fit, np.asarray(theta), strict=True)})
        return out

    def log_prior(self, theta: np.ndarray) -> float:
        """The fitted parameters' log prior at ``theta`` (d,), up to a constant."""
        return float(sum(p.log_prior(float(v)) for p, v in zip(self.varied, theta, strict=True)))

    def unit_to_theta(self, u: np.ndarray) -> np.ndarray:
        """Points of the unit cube (m, d) mapped into the bounds (linearly)."""
        return np.asarray(self.lower + np.asarray(u) * (self.upper - self.lower))

    def theta_to_unit(self, theta: np.ndarray) -> np.ndarray:
        """The inverse of :meth:`unit_to_theta`."""
        return np.asarray((np.asarray(theta) - self.lower) / (self.upper - self.lower))


@dataclass(frozen=True)
class SimParams:
    """Fitted simulator parameters, as ``sim-params.yaml`` holds them.

    Attributes
    ----------
    values : dict of str to float
        Each fitted and identified parameter's value (units as :data:`DEFAULT_PARAMETERS`).
    intervals : dict of str to (float, float)
        Their 95% profile-likelihood intervals; the domain randomization's ranges.
    not_identified : tuple of str
        Fitted parameters the data could not pin down: left at the simulator's default.
    extra : dict
        What else the file records (data, cross-validation, fit time): kept, not interpreted.
    """

    values: dict[str, float]
    intervals: dict[str, tuple[float, float]] = field(default_factory=dict)
    not_identified: tuple[str, ...] = ()
    extra: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name, value in self.values.items():
            if name not in NAMES:
                raise InputError(
                    f"unknown simulator parameter {name!r}: expected one of {', '.join(NAMES)}"
                )
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise InputError(f"{name} must be a finite number >= 0, got {value!r}")
        for name, (lo, hi) in self.intervals.items():
            if name not in self.values or not lo <= self.values[name] <= hi:
                raise InputError(f"{name}: its interval [{lo}, {hi}] must hold its value")

    def apply(self, config: SimConfig) -> SimConfig:
        """``config`` with the fitted values in place of the defaults."""
        v = self.values
        contact = config.contact
        if "friction" in v or "pad_patch_radius" in v:
            contact = dataclasses.replace(
                contact,
                friction=v.get("friction", contact.friction),
                pad_patch_radius=v.get("pad_patch_radius", contact.pad_patch_radius),
            )
        return dataclasses.replace(
            config,
            contact=contact,
            grip_force=v.get("grip_force", config.grip_force),
            object_mass=v.get("object_mass", config.object_mass),
            pose_noise=v.get("pose_noise", config.pose_noise),
            yaw_noise=v.get("yaw_noise", config.yaw_noise),
        )

    def range(self, name: str) -> tuple[float, float] | None:
        """The fitted interval of ``name`` (a domain randomization range), or None."""
        return self.intervals.get(name)


def sim_params_document(params: SimParams) -> dict[str, Any]:
    """What ``sim-params.yaml`` holds (the :func:`load_sim_params` schema)."""
    return {
        "schema": SCHEMA,
        "version": VERSION,
        "units": {p.name: p.unit or "1" for p in DEFAULT_PARAMETERS},
        "values": {k: float(v) for k, v in params.values.items()},
        "intervals_95": {k: [float(a), float(b)] for k, (a, b) in params.intervals.items()},
        "not_identified": list(params.not_identified),
        **params.extra,
    }


def save_sim_params(params: SimParams, path: str | Path) -> None:
    """Write ``sim-params.yaml`` (atomically)."""
    import yaml

    from analytic_planner.outputs import atomic_outputs

    with atomic_outputs() as outputs:
        outputs.write_text(path, yaml.safe_dump(sim_params_document(params), sort_keys=False))


def load_sim_params(path: str | Path) -> SimParams:
    """Read a ``sim-params.yaml``.

    Raises
    ------
    InputError
        Missing file, not YAML, another schema, or values outside what a parameter can be.
    """
    import yaml

    path = Path(path)
    if not path.is_file():
        raise InputError(f"simulator parameters not found: {path}")
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: not a YAML file ({exc.__class__.__name__})") from None
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
        raise InputError(f"{path}: not a sawyer-grasp simulator parameter file (no {SCHEMA})")
    if doc.get("version") != VERSION:
        raise InputError(f"{path}: version {doc.get('version')!r}, this tool reads {VERSION}")
    values, intervals = doc.get("values"), doc.get("intervals_95", {})
    if not isinstance(values, dict) or not isinstance(intervals, dict):
        raise InputError(f"{path}: 'values' and 'intervals_95' must be mappings")
    try:
        pairs = {k: (float(v[0]), float(v[1])) for k, v in intervals.items()}
    except (TypeError, ValueError, IndexError):
        raise InputError(f"{path}: each interval must be [lower, upper]") from None
    known = ("schema", "version", "units", "values", "intervals_95", "not_identified")
    try:
        return SimParams(
            values=dict(values),
            intervals=pairs,
            not_identified=tuple(doc.get("not_identified") or ()),
            extra={k: v for k, v in doc.items() if k not in known},
        )
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None
