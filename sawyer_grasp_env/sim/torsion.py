"""Torsional friction at the pads: the soft-finger twist law Bullet does not simulate.

A pad pressed on a curved surface touches it in a small patch. Under a twist about the contact
normal the patch resists up to ``gamma N`` with ``gamma = (2/3) mu a`` for uniform pressure on a
disc of radius ``a`` (Howe and Cutkosky, IJRR 1996), and slips beyond it. PyBullet 3.2.7
does not honour its spinning-friction coefficient at multibody contacts (measured: the same
outcome for coefficients 0 and 1 m, with every constraint solver), and its implicit friction
cone resists any twist at a one-point contact. The simulator therefore runs Bullet's pyramid
friction (no twist resistance at a point) and adds this law as an external torque each step.

Flat contacts need no help: Bullet gives a pad on a face several contact points, and their
lateral friction resists a twist over the patch's real extent. The law is applied to a pad only
when its contact points span less than the patch radius (a point contact).

The law is a stick-slip spring: while sticking, a torsional spring anchored where the twist
began (stiffness ``k``, damping ``c``) holds the patch; once its torque would exceed the limit
the patch slides at the limit and the anchor follows.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sawyer_grasp_env.sim.config import ContactPhysics

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class TwistStep:
    """One step of the stick-slip law.

    Attributes
    ----------
    torque : float
        Torque on the object about the contact normal, N m (opposes the relative twist).
    twist : float
        The spring's stretch after the step, rad.
    slipping : bool
        Whether the patch slid this step (torque at the limit).
    """

    torque: float
    twist: float
    slipping: bool


def twist_step(
    twist: float,
    rate: float,
    limit: float,
    stiffness: float,
    damping: float,
    dt: float,
) -> TwistStep:
    """Advance the patch's stick-slip spring by one step.

    Parameters
    ----------
    twist : float
        The spring's stretch so far, rad (0 when the contact began).
    rate : float
        Angular velocity of the object relative to the pad about the contact normal, rad/s.
    limit : float
        Largest torque the patch transmits, ``gamma N``, N m (>= 0).
    stiffness, damping : float
        The spring's stiffness (N m/rad) and damping (N m s/rad).
    dt : float
        Time step, s.

    Returns
    -------
    TwistStep

    Examples
    --------
    A slow twist well under the limit sticks; a large one slides at the limit.

    >>> twist_step(0.0, 0.1, limit=1.0, stiffness=10.0, damping=0.0, dt=0.01).torque
    -0.01
    >>> s = twist_step(0.5, 0.0, limit=1.0, stiffness=10.0, damping=0.0, dt=0.01)
    >>> s.torque, s.twist, s.slipping
    (-1.0, 0.1, True)
    """
    stretched = twist + rate * dt
    trial = -stiffness * stretched - damping * rate
    if abs(trial) <= limit:
        return TwistStep(trial, stretched, False)
    torque = math.copysign(limit, trial)
    return TwistStep(torque, -torque / stiffness, True)


def point_contact(
    points: Sequence[Sequence[float]], normal: Sequence[float], patch_radius: float
) -> bool:
    """Whether contact points on one pad form a point contact (span under the patch radius).

    Plain Python: it runs every physics step on Bullet's one to four points.

    Parameters
    ----------
    points : (n, 3) float
        The pad's contact points, world frame, m (n >= 1).
    normal : (3,) float
        Unit contact normal.
    patch_radius : float
        The pad's patch radius, m.

    Examples
    --------
    >>> point_contact([(0.0, 0, 0), (0.001, 0.01, 0)], (0.0, 1.0, 0.0), 0.005)
    True
    >>> point_contact([(-0.01, 0, 0), (0.01, 0, 0)], (0.0, 1.0, 0.0), 0.005)
    False
    """
    m = len(points)
    centre = [sum(p[j] for p in points) / m for j in range(3)]
    for p in points:
        d = [p[j] - centre[j] for j in range(3)]
        along = d[0] * normal[0] + d[1] * normal[1] + d[2] * normal[2]
        if sum((d[j] - along * normal[j]) ** 2 for j in range(3)) >= patch_radius**2:
            return False
    return True


def spring_constants(inertia: float, dt: float, ratio: float) -> tuple[float, float]:
    """Stiffness and damping of the sticking spring for an object of rotational inertia
    ``inertia`` (kg m^2) about the normal: ``k = ratio * I / dt^2`` (explicit integration is
    stable for ``k dt^2 / I < 4``) and half-critical damping ``c = sqrt(k I)``.

    Examples
    --------
    >>> spring_constants(1e-4, 0.01, 1.0)
    (1.0, 0.01)
    """
    k = ratio * inertia / dt**2
    return k, math.sqrt(k * inertia)


class PadTorsion:
    """Applies :func:`twist_step` at both pads before each physics step.

    Parameters
    ----------
    client : pybullet client
    robot, finger_links : int, list of int
        The robot body and its two finger links.
    contact : ContactPhysics
        ``pad_patch_radius`` and ``torsion_stiffness_ratio``.
    dt : float
        Physics time step, s.
    """

    def __init__(
        self, client: Any, robot: int, finger_links: list[int], contact: ContactPhysics, dt: float
    ) -> None:
        self.robot, self.links = robot, list(finger_links)
        self.contact, self.dt = contact, dt
        self.body, self.inertia, self.gamma = -1, (0.0, 0.0, 0.0), 0.0
        self.twists = dict.fromkeys(self.links, 0.0)
        # bound once: BulletClient builds a new partial on every attribute access, and this
        # runs every physics step
        self._contacts = client.getContactPoints
        self._velocity = client.getBaseVelocity
        self._pose = client.getBasePositionAndOrientation
        self._link_state = client.getLinkState
        self._matrix = client.getMatrixFromQuaternion
        self._torque = client.applyExternalTorque
        self._world = client.WORLD_FRAME

    def reset(self, body: int, inertia: np.ndarray, friction: float) -> None:
        """A new object ``body`` with principal moments ``inertia`` (kg m^2, body frame) and
        Coulomb ``friction``; the patches start unstretched."""
        i1, i2, i3 = (float(x) for x in inertia)
        self.body, self.inertia = body, (i1, i2, i3)
        self.gamma = self.contact.torsional_friction(friction)
        self.twists = dict.fromkeys(self.links, 0.0)

    def apply(self) -> None:
        """Read the pads' contacts with the object and apply each point contact's patch torque
        (on the object and, opposite, on the pad).

        Runs every physics step, so it works on Bullet's tuples in plain Python (a numpy
        version cost a quarter of the simulation time).
        """
        if self.body < 0:  # no object yet (-1 would match every body)
            return
        by_link: dict[int, list[tuple]] = {link: [] for link in self.links}  # type: ignore[type-arg]
        for pt in self._contacts(self.robot, self.body):
            if pt[3] in by_link and pt[9] > 0:
                by_link[pt[3]].append(pt)
        motion = None
        for link, points in by_link.items():
            # contactNormalOnB points from the object (B) to the pad (A)
            if not points or not point_contact(
                [pt[6] for pt in points], points[0][7], self.contact.pad_patch_radius
            ):
                self.twists[link] = 0.0
                continue
            motion = motion or self._motion(link)
            self._twist(link, points[0][7], sum(pt[9] for pt in points), *motion)

    def _motion(self, link: int) -> tuple[Vec3, tuple[float, ...]]:
        """The object's angular velocity relative to the pads (the fingers slide, so both pads
        turn with the hand), world frame, and its rotation matrix (row-major)."""
        w_obj = self._velocity(self.body)[1]
        w_pad = self._link_state(self.robot, link, computeLinkVelocity=1)[7]
        w_rel = (w_obj[0] - w_pad[0], w_obj[1] - w_pad[1], w_obj[2] - w_pad[2])
        return w_rel, tuple(self._matrix(self._pose(self.body)[1]))

    def _twist(self, link: int, n: Vec3, force: float, w_rel: Vec3, R: tuple[float, ...]) -> None:
        # inertia about the normal: sum over principal axes (the columns of R) of I_i (axis.n)^2
        inertia_n = sum(
            self.inertia[i] * (R[i] * n[0] + R[3 + i] * n[1] + R[6 + i] * n[2]) ** 2
            for i in range(3)
        )
        k, damping = spring_constants(inertia_n, self.dt, self.contact.torsion_stiffness_ratio)
        rate = w_rel[0] * n[0] + w_rel[1] * n[1] + w_rel[2] * n[2]
        step = twist_step(self.twists[link], rate, self.gamma * force, k, damping, self.dt)
        self.twists[link] = step.twist
        torque = [step.torque * x for x in n]
        self._torque(self.body, -1, torque, self._world)
        self._torque(self.robot, link, [-t for t in torque], self._world)
