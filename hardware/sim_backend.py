"""The PyBullet Sawyer as a replay backend (its own ground-truth judge).

The simulated object rests where the simulator put it; a simulated AR tag on it is read
``readings`` times with ``tag_noise`` (m, and the same in radians) and calibrated like a real
one, so the replay aims at the calibrated pose, as on the robot. Execution is the simulator's
run of the checked plan the robot would get (its joint motions, by PyBullet's motors); the
outcome is measured (lift, upright placing), not guessed. Trials follow on from each other as
on the robot: the object stays where the last trial put it back, placed or dropped it, and each
calibration reads the tag where the object is now (not seen once it has left the table).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from hardware.calibration import Calibration, ObjectNotSeen, TagOffset, calibrate
from robot_core.motion import StepPlan
from robot_core.outcome import AttemptOutcome
from robot_core.robot import NEUTRAL
from robot_core.sequence import GraspSequence, Phase, SequenceConfig


class SimBackend:
    """Replay on the simulated Sawyer.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        The object.
    sequence : SequenceConfig
    place : bool
    rng : numpy.random.Generator
        Draws the simulated tag readings.
    tag_noise : float
        Standard deviation of each simulated tag reading, m (and rad).
    readings : int
    """

    name = "sim"

    def __init__(
        self,
        mesh: Any,
        sequence: SequenceConfig,
        place: bool,
        rng: np.random.Generator,
        tag_noise: float = 0.001,
        readings: int = 10,
    ) -> None:
        from sawyer_grasp_env.sim import GraspSimulator, SimConfig

        self.sim = GraspSimulator(mesh, SimConfig(place=place, sequence=sequence))
        self.rng, self.tag_noise, self.readings = rng, tag_noise, readings

    def calibrate(self) -> Calibration:
        """A simulated tag at the object's mesh frame, where the object is now, read with
        noise, then calibrated; :class:`hardware.calibration.ObjectNotSeen` once the object
        has left the table."""
        truth = self.sim.object_pose()
        if not on_table(truth, self.sim.cfg.table_height):
            raise ObjectNotSeen(
                f"the simulated object left the table (at {np.round(truth[:3, 3], 3).tolist()} m)"
            )
        readings = noisy_readings(truth, self.readings, self.tag_noise, self.rng)
        return calibrate(readings, TagOffset("simulated", 0, np.eye(4)))

    def joint_positions(self) -> np.ndarray:
        """Every simulated attempt starts from the neutral pose."""
        return np.asarray(NEUTRAL, dtype=np.float64)

    def execute(self, plans: list[StepPlan], sequence: GraspSequence) -> AttemptOutcome:
        """The simulator follows the checked plan's joint motions (PyBullet's motors), following
        on from the last trial."""
        T_grasp = sequence.step(Phase.APPROACH).T_base_tip
        return self.sim.execute(T_grasp, follow_on=True, sequence=sequence, plans=plans)

    def stop(self) -> None:
        """Nothing keeps moving between simulated steps."""

    def close(self) -> None:
        """Disconnect the simulator."""
        self.sim.close()


def noisy_readings(
    T_base_tag: np.ndarray, count: int, noise: float, rng: np.random.Generator
) -> list[np.ndarray]:
    """``count`` simulated readings of a tag at ``T_base_tag``: each perturbed in its own frame
    by a rotation vector and a translation drawn from N(0, ``noise``) per axis (rad, m)."""
    out = []
    for _ in range(count):
        delta = np.eye(4)
        delta[:3, :3] = Rotation.from_rotvec(rng.normal(0.0, noise, 3)).as_matrix()
        delta[:3, 3] = rng.normal(0.0, noise, 3)
        out.append(T_base_tag @ delta)
    return out


def on_table(T_base_obj: np.ndarray, table_z: float, below: float = 0.05) -> bool:
    """Whether an object is still on (or above) the table top at ``table_z`` and within the
    table's reach of the robot: what the camera watching the table can see."""
    p = T_base_obj[:3, 3]
    return bool(p[2] > table_z - below and np.linalg.norm(p[:2]) < 1.5)
