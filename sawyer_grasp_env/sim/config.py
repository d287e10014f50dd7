"""Configuration of the grasp simulation (one frozen dataclass; units in the field comments)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SimConfig:
    """Scene, physics, motion and success thresholds of a simulated grasp attempt.

    Frames: the world frame is the robot's base frame (right_arm_base_link); the table top is the
    plane ``z = table_height``.

    Attributes
    ----------
    time_step : float
        Physics step, s (240 Hz).
    table_height : float
        Table top z, m.
    object_xy : (2,) float
        Where the object's origin rests on the table, m.
    object_yaw : float
        Object yaw about the world z axis, rad.
    object_mass : float
        kg (the handout's 0.25).
    lateral_friction : float
        Coulomb friction between object and pads and between object and table (the handout's mu).
    spinning_friction : float
        Torsional friction, m: Bullet caps the moment about the contact normal at
        ``spinning_friction * normal force``, the same law as the soft-finger cone
        ``|f4| <= gamma f3``, so this is gamma (the handout's 0.1).
    grip_force : float
        Force limit of each finger's motor, N (the URDF effort limit is 20 N).
    finger_slot : int
        Finger slot 2-4 of the gripper (slot 3 opens 3.45-7.62 cm).
    pregrasp_offset : float
        Start of the approach, behind the grasp along the tip's z axis, m.
    approach_speed, lift_speed, transport_speed : float
        Cartesian speeds, m/s.
    close_time : float
        Longest time the fingers may take to close, s.
    lift_height : float
        m above the grasp.
    hold_time : float
        s held at the top.
    shake : bool
        Shake (+-2 cm along world y, 2 Hz) during the hold.
    place : bool
        Also transport, lower, release and check the object stays upright.
    place_offset : (2,) float
        Transport in the table plane, m.
    settle_time : float
        s after release before judging the placement.
    lift_threshold : float
        Object must stay this far above its start for the whole hold, m.
    upright_tolerance : float
        Placed object's z axis within this angle of its start, rad.
    pose_noise : float
        Standard deviation of the believed object position error per table axis, m.
    yaw_noise : float
        Standard deviation of the believed object yaw error, rad.
    max_speed : float
        An object faster than this (m/s) means the physics blew up.
    ik_tolerance : float
        Largest tip position error accepted from inverse kinematics, m.
    """

    time_step: float = 1.0 / 240.0
    table_height: float = -0.15
    object_xy: tuple[float, float] = (0.65, 0.0)
    object_yaw: float = 0.0
    object_mass: float = 0.25
    lateral_friction: float = 0.5
    spinning_friction: float = 0.1
    grip_force: float = 20.0
    finger_slot: int = 3
    pregrasp_offset: float = 0.10
    approach_speed: float = 0.25
    lift_speed: float = 0.25
    transport_speed: float = 0.3
    close_time: float = 0.6
    lift_height: float = 0.15
    hold_time: float = 1.0
    shake: bool = False
    place: bool = False
    place_offset: tuple[float, float] = (0.0, -0.15)
    settle_time: float = 0.5
    lift_threshold: float = 0.05
    upright_tolerance: float = 0.17453292519943295
    pose_noise: float = 0.0
    yaw_noise: float = 0.0
    max_speed: float = 5.0
    ik_tolerance: float = 0.005

    def __post_init__(self) -> None:
        positive = ("time_step", "object_mass", "grip_force", "approach_speed", "lift_speed")
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")
        for name in (
            "pose_noise",
            "yaw_noise",
            "lateral_friction",
            "spinning_friction",
            "hold_time",
        ):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")
        if self.finger_slot not in (2, 3, 4):
            raise ValueError(f"finger_slot must be 2, 3 or 4, got {self.finger_slot!r}")
