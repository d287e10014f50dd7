"""Configuration of the contact model and the grasp metrics.

All metric parameters live in one frozen dataclass, :class:`GraspConfig`, so a set of scores
can always be traced back to the exact model that produced it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from analytic_planner._types import FloatArray
from analytic_planner.gripper import GripperSpec
from meshes.errors import InputError

#: Pre-grasp pose behind the grasp along the approach axis, m: where the planner's collision sweep
#: starts and where the executed approach (simulated or real) begins.
PREGRASP_OFFSET = 0.10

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
