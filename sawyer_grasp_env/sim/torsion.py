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

from dataclasses import dataclass
from typing import Any

import numpy as np

from sawyer_grasp_env.sim.config import ContactPhysics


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
        return TwistStep(float(trial), float(stretched), False)
    torque = float(np.copysign(limit, trial))
    return TwistStep(torque, -torque / stiffness, True)


def point_contact(points: np.ndarray, normal: np.ndarray, patch_radius: float) -> bool:
    """Whether contact points on one pad form a point contact (span under the patch radius).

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
    >>> n = np.array([0.0, 1.0, 0.0])
    >>> point_contact(np.array([[0.0, 0, 0], [0.001, 0.01, 0]]), n, 0.005)
    True
    >>> point_contact(np.array([[-0.01, 0, 0], [0.01, 0, 0]]), n, 0.005)
    False
    """
    p = np.asarray(points, dtype=float)
    offsets = p - p.mean(axis=0)
    in_plane = offsets - np.outer(offsets @ normal, normal)
    return bool(np.linalg.norm(in_plane, axis=1).max() < patch_radius)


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
    return float(k), float(np.sqrt(k * inertia))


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
        self.client, self.robot, self.links = client, robot, list(finger_links)
        self.contact, self.dt = contact, dt
        self.body, self.inertia, self.gamma = -1, np.zeros(3), 0.0
        self.twists = [0.0 for _ in self.links]

    def reset(self, body: int, inertia: np.ndarray, friction: float) -> None:
        """A new object ``body`` with principal moments ``inertia`` (kg m^2, body frame) and
        Coulomb ``friction``; the patches start unstretched."""
        self.body, self.inertia = body, np.asarray(inertia, dtype=float)
        self.gamma = self.contact.torsional_friction(friction)
        self.twists = [0.0 for _ in self.links]

    def apply(self) -> None:
        """Read each pad's contacts with the object and apply the patch torque (object and pad)."""
        c = self.client
        if self.body < 0:  # no object yet (-1 would match every body)
            return
        for i, link in enumerate(self.links):
            points = c.getContactPoints(self.robot, self.body, linkIndexA=link)
            normal_force = sum(pt[9] for pt in points)
            if not points or normal_force <= 0:
                self.twists[i] = 0.0
                continue
            # contactNormalOnB points from the object (B) to the pad (A)
            normal = np.asarray(points[0][7], dtype=float)
            xyz = np.array([pt[6] for pt in points])
            if not point_contact(xyz, normal, self.contact.pad_patch_radius):
                self.twists[i] = 0.0
                continue
            self._twist(i, link, normal, normal_force)

    def _twist(self, i: int, link: int, normal: np.ndarray, normal_force: float) -> None:
        c = self.client
        _, w_obj = c.getBaseVelocity(self.body)
        w_pad = c.getLinkState(self.robot, link, computeLinkVelocity=1)[7]
        rate = float((np.asarray(w_obj) - np.asarray(w_pad)) @ normal)
        quat = c.getBasePositionAndOrientation(self.body)[1]
        R = np.asarray(c.getMatrixFromQuaternion(quat)).reshape(3, 3)
        inertia_n = float(normal @ (R * self.inertia) @ R.T @ normal)
        k, damping = spring_constants(inertia_n, self.dt, self.contact.torsion_stiffness_ratio)
        step = twist_step(self.twists[i], rate, self.gamma * normal_force, k, damping, self.dt)
        self.twists[i] = step.twist
        torque = step.torque * normal
        c.applyExternalTorque(self.body, -1, torque.tolist(), c.WORLD_FRAME)
        c.applyExternalTorque(self.robot, link, (-torque).tolist(), c.WORLD_FRAME)
