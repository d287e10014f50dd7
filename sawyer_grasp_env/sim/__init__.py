"""PyBullet simulation of the Sawyer executing planned grasps (lift, and place without toppling)."""

from sawyer_grasp_env.sim.config import SimConfig
from sawyer_grasp_env.sim.execute import GraspSimulator
from sawyer_grasp_env.sim.outcome import AttemptOutcome

__all__ = ["AttemptOutcome", "GraspSimulator", "SimConfig"]
