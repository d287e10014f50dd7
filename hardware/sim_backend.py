"""The PyBullet Sawyer as a replay backend (its own ground-truth judge).

The simulated object rests where the simulator put it; a simulated AR tag on it is read
``readings`` times with ``tag_noise`` (m, and the same in radians) and calibrated like a real
one, so the replay aims at the calibrated pose, as on the robot. Execution is the simulator's
own run of the same grasp sequence (PyBullet's IK and motors); the outcome is measured (lift,
upright placing), not guessed.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from hardware.calibration import Calibration, TagOffset, calibrate
from hardware.motion import StepPlan
from hardware.outcome import AttemptOutcome
from hardware.robot import NEUTRAL
from hardware.sequence import GraspSequence, Phase, SequenceConfig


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
        """A simulated tag at the object's mesh frame, read with noise, then calibrated."""
        truth = self.sim.T_world_obj0
        readings = []
        for _ in range(self.readings):
            noise = np.eye(4)
            noise[:3, :3] = Rotation.from_rotvec(self.rng.normal(0, self.tag_noise, 3)).as_matrix()
            noise[:3, 3] = self.rng.normal(0, self.tag_noise, 3)
            readings.append(truth @ noise)
        return calibrate(readings, TagOffset("simulated", 0, np.eye(4)))

    def joint_positions(self) -> np.ndarray:
        """Every simulated attempt starts from the neutral pose."""
        return np.asarray(NEUTRAL, dtype=np.float64)

    def execute(self, plans: list[StepPlan], sequence: GraspSequence) -> AttemptOutcome:
        """The simulator runs the sequence's grasp (PyBullet's own IK and motors)."""
        return self.sim.execute(sequence.step(Phase.APPROACH).T_base_tip)

    def stop(self) -> None:
        """Nothing keeps moving between simulated steps."""

    def close(self) -> None:
        """Disconnect the simulator."""
        self.sim.close()
