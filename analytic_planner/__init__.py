"""Analytic grasp planning for parallel-jaw grasps: soft-finger contacts and grasp metrics.

__version__ is the package version written into plan files.

Pure numpy/scipy/trimesh/cvxpy: this package never imports a simulator, gymnasium, torch or ROS.
"""

from analytic_planner.closure import force_closure
from analytic_planner.config import STANDARD_GRAVITY, GraspConfig
from analytic_planner.contacts import cone_facets, cone_generators, contact_frames, grasp_map
from analytic_planner.ferrari import ferrari_canny
from analytic_planner.gravity import gravity_resistance

__version__ = "0.1.0"

__all__ = [
    "STANDARD_GRAVITY",
    "GraspConfig",
    "cone_facets",
    "cone_generators",
    "contact_frames",
    "ferrari_canny",
    "force_closure",
    "grasp_map",
    "gravity_resistance",
]
