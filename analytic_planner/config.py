"""Configuration of the contact model and the grasp metrics.

All metric parameters live in one frozen dataclass, :class:`GraspConfig`, so a set of scores
can always be traced back to the exact model that produced it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from analytic_planner._types import FloatArray
from analytic_planner.gripper import GripperSpec
from analytic_planner.ranking import PLAN_METRICS, PlanMetric
from sawyer_grasp_common.errors import InputError

#: Pre-grasp pose behind the grasp along the approach axis, m: where the planner's collision sweep
#: starts and where the executed approach (simulated or real) begins.
PREGRASP_OFFSET = 0.10
#: Every gripper part, along the whole approach, stays this far above the table, metres.
TABLE_MARGIN = 0.005

#: Standard gravity used throughout the project (m/s^2). The course code uses 9.8 or 9.81;
#: we use 9.81.
STANDARD_GRAVITY = 9.81


Perturbation = Literal["contacts", "tangent", "pose"]


@dataclass(frozen=True)
class RobustConfig:
    """Disturbance model of robust force closure (see :mod:`analytic_planner.robust`).

    Attributes
    ----------
    perturbation : {"contacts", "tangent", "pose"}
    n_samples : int
        Monte Carlo draws per grasp.
    sigma_contact : float
        Standard deviation of contact noise per axis, metres.
    sigma_translation : float
        Standard deviation of tip-pose translation noise per axis, metres (``"pose"``).
    sigma_rotation : float
        Standard deviation of tip-pose rotation noise per axis, radians (``"pose"``).
    jaw_opening : float
        Opening the fingers close from, metres (``"pose"``): the default gripper's open gap
        (slot 3, 7.62 cm; the handout rounds it to 7.5 cm). The planner sets it from the
        gripper it plans for.
    """

    perturbation: Perturbation = "pose"
    n_samples: int = 100
    sigma_contact: float = 0.005
    sigma_translation: float = 0.005
    sigma_rotation: float = 0.05
    jaw_opening: float = GripperSpec().open_gap

    def __post_init__(self) -> None:
        if self.perturbation not in ("contacts", "tangent", "pose"):
            raise InputError(
                f"perturbation must be contacts, tangent or pose, got {self.perturbation!r}"
            )
        if int(self.n_samples) != self.n_samples or self.n_samples < 1:
            raise InputError(f"n_samples must be a positive integer, got {self.n_samples!r}")
        for name in ("sigma_contact", "sigma_translation", "sigma_rotation", "jaw_opening"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0:
                raise InputError(f"{name} must be a finite number >= 0, got {value!r}")


def _vec3(value: object, name: str) -> tuple[float, float, float]:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise InputError(f"{name} must be 3 finite numbers, got {value!r}")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


@dataclass(frozen=True)
class GraspConfig:
    """Soft-finger contact model and metric parameters (course defaults).

    Attributes
    ----------
    mu : float
        Coulomb friction coefficient (dimensionless).
    gamma : float
        Torsional friction coefficient: ``|f4| <= gamma * f3`` with ``f4`` in N m and ``f3`` in N,
        so gamma is a length in metres.
    mass : float
        Object mass in kg, for gravity resistance.
    gravity : float
        Gravitational acceleration in m/s^2.
    gravity_direction : (3,) float
        Unit direction of gravity in the object frame (default: the object's -z, i.e. the object
        frame is upright).
    center_of_mass : (3,) float
        Centre of mass in the object frame, metres.
    torque_reference : (3,) float
        Point about which torques of the grasp map are taken, object frame, metres.
    num_facets : int
        Number of edges of the polygonal friction pyramid inscribed in each friction cone.
    torque_scale : float
        Torque rows of the grasp map are multiplied by this before Ferrari-Canny (1/m).
        1.0 keeps torques in N m (the handout's unscaled form); 1/r_max is GraspIt!'s choice.
    robust : RobustConfig
        Disturbance model of robust force closure.
    """

    mu: float = 0.5
    gamma: float = 0.1
    mass: float = 0.25
    gravity: float = STANDARD_GRAVITY
    gravity_direction: tuple[float, float, float] = (0.0, 0.0, -1.0)
    center_of_mass: tuple[float, float, float] = (0.0, 0.0, 0.0)
    torque_reference: tuple[float, float, float] = (0.0, 0.0, 0.0)
    num_facets: int = 32
    torque_scale: float = 1.0
    robust: RobustConfig = field(default_factory=RobustConfig)

    def __post_init__(self) -> None:
        for name in ("mu", "gamma", "mass", "gravity", "torque_scale"):
            value = getattr(self, name)
            if not np.isfinite(value) or value < 0:
                raise InputError(f"{name} must be a finite number >= 0, got {value!r}")
        if self.torque_scale == 0:
            raise InputError("torque_scale must be > 0, got 0")
        if int(self.num_facets) != self.num_facets or self.num_facets < 3:
            raise InputError(f"num_facets must be an integer >= 3, got {self.num_facets!r}")
        direction = np.asarray(_vec3(self.gravity_direction, "gravity_direction"))
        norm = float(np.linalg.norm(direction))
        if norm < 1e-12:
            raise InputError("gravity_direction must be a non-zero vector, got (0, 0, 0)")
        object.__setattr__(self, "gravity_direction", tuple(float(x) for x in direction / norm))
        object.__setattr__(self, "center_of_mass", _vec3(self.center_of_mass, "center_of_mass"))
        object.__setattr__(
            self, "torque_reference", _vec3(self.torque_reference, "torque_reference")
        )
        object.__setattr__(self, "num_facets", int(self.num_facets))

    @property
    def gravity_wrench(self) -> FloatArray:
        """(6,) float: wrench of gravity about :attr:`torque_reference` (N, N m), object frame."""
        force = self.mass * self.gravity * np.asarray(self.gravity_direction)
        lever = np.asarray(self.center_of_mass) - np.asarray(self.torque_reference)
        return np.concatenate([force, np.cross(lever, force)])


@dataclass(frozen=True)
class PlannerConfig:
    """How the planner samples, filters and ranks.

    Attributes
    ----------
    sampler : {"antipodal", "surface_pairs"}
        Antipodal ray sampler, or the handout's random surface pairs.
    candidates : int
        Contact pairs to collect within the gripper's opening range.
    approaches : int
        Approach directions tried per pair, evenly spaced about the closing axis, from the one
        nearest straight down; the first collision-free one is kept.
    metric : {"gravity", "ferrari_canny", "robust_force_closure", "combined"}
        Ranking metric; ``"combined"`` is the weighted mean of the three metrics' percentile ranks.
    weights : (3,) float
        Weights of gravity, Ferrari-Canny and robust force closure for ``"combined"``.
    top_k : int
        Grasps returned.
    pregrasp_offset : float
        Distance of the pre-grasp pose behind the grasp along the approach axis, metres.
    table_margin : float
        Every gripper part, along the whole approach, stays this far above the table, metres.
    object_clearance : float
        The gripper's body, connector plate and wrist, along the whole approach, stay this far
        from the object, metres (:func:`analytic_planner.gripper.padded`): the object is never
        quite where the calibration says (the simulator's and the demo's calibration noise is
        5 mm per table axis and 2 degrees), and a deep grasp whose body passes closer hits a
        sloped top when the object is off. The fingers keep the slot's own clearance.
    table_z : float, optional
        Table height in the object frame; default: the mesh's lowest point (its resting pose).
    antipodal_jitter : float
        Direction noise of the antipodal sampler.
    friction_cone_filter : bool
        Antipodal sampler keeps only lines inside both friction cones (``arctan(mu)``).
    dedupe_distance : float
        Grasps whose contacts are all within this distance (metres) ...
    dedupe_angle : float
        ... and whose approaches are within this angle (rad) are duplicates; the better is kept.
    mc_samples : int
        Unit wrenches of the Monte Carlo Ferrari-Canny score.
    rescore_samples : int
        The chosen grasps' robust force closure is estimated again from this many fresh
        disturbances before it is shown or written (0: not). The ranking picks the best of
        noisy estimates, so the winners' first estimates are biased upward (the winner's
        curse); the fresh estimate is not. The ranking itself keeps the first estimate.
    model : str or None
        Success model file of ``metric="learned"`` (:mod:`analytic_planner.learned`).
    refill_rounds : int
        When fewer than ``top_k`` distinct grasps survive every check (the width, the
        collisions, force closure, the robot check), up to this many more rounds of
        ``candidates`` pairs are drawn (from the same generator: the same seed, the same
        plan), checked and scored, and the ranking is made again over all of them.
    """

    sampler: Literal["antipodal", "surface_pairs"] = "antipodal"
    candidates: int = 1000
    approaches: int = 8
    metric: PlanMetric = "ferrari_canny"
    weights: tuple[float, float, float] = (1.0, 1.0, 1.0)
    top_k: int = 3
    pregrasp_offset: float = PREGRASP_OFFSET
    table_margin: float = TABLE_MARGIN
    object_clearance: float = 0.005
    table_z: float | None = None
    antipodal_jitter: float = 0.2
    friction_cone_filter: bool = True
    dedupe_distance: float = 0.01
    dedupe_angle: float = float(np.radians(20.0))
    mc_samples: int = 1000
    rescore_samples: int = 1000
    model: str | None = None
    refill_rounds: int = 3

    def __post_init__(self) -> None:
        if self.sampler not in ("antipodal", "surface_pairs"):
            raise InputError(f"sampler must be antipodal or surface_pairs, got {self.sampler!r}")
        if self.metric not in PLAN_METRICS:
            raise InputError(
                f"metric must be one of {', '.join(PLAN_METRICS)}, got {self.metric!r}"
            )
        if (self.metric == "learned") != (self.model is not None):
            raise InputError(
                "--metric learned needs --model PATH (a success model from 'sawyer-grasp "
                "predictor', or 'shipped'), and --model needs --metric learned"
            )
        for name in ("candidates", "approaches", "top_k", "mc_samples"):
            value = getattr(self, name)
            if int(value) != value or value < 1:
                raise InputError(f"{name} must be a positive integer, got {value!r}")
        for name in ("rescore_samples", "refill_rounds"):
            value = getattr(self, name)
            if int(value) != value or value < 0:
                raise InputError(f"{name} must be a whole number >= 0, got {value!r}")
        finite = all(math.isfinite(w) and w >= 0 for w in self.weights)
        if len(self.weights) != 3 or not finite or sum(self.weights) <= 0:
            raise InputError(
                f"weights must be 3 non-negative numbers, not all 0, got {self.weights}"
            )
        margins = (self.pregrasp_offset, self.table_margin, self.object_clearance)
        if not all(0 <= v < math.inf for v in margins):
            raise InputError("pregrasp_offset, table_margin and object_clearance must be >= 0")
