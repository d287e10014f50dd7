"""The numbers that describe one grasp candidate to a policy or a learned success model.

One definition for SawyerGrasp-v0's observation slots, the grasp datasets and the learned
ranking of ``sawyer-grasp plan --metric learned`` (where the world is the object frame: the
object upright as in its mesh file). Pure numpy.
"""

from __future__ import annotations

import numpy as np

from analytic_planner.config import STANDARD_GRAVITY, GraspConfig
from analytic_planner.ranking import REGISTRY

#: The features in order; the env's observation slot, a dataset's ``features`` column.
FEATURE_NAMES: tuple[str, ...] = (
    "valid",
    "gravity_score",
    "ferrari_canny",
    "robust_force_closure",
    "width",
    "approach_x",
    "approach_y",
    "approach_z",
    "closing_x",
    "closing_y",
    "closing_z",
    "contact0_x",
    "contact0_y",
    "contact0_z",
    "contact1_x",
    "contact1_y",
    "contact1_z",
)

#: Object mass of the metric model the candidates are scored with, kg (the course's).
MODEL_MASS = GraspConfig().mass
#: The width that maps to 1, m (the scores' features are the metric registry's).
WIDTH_SCALE = 0.075


def grasp_features(
    gravity_resistance: float,
    ferrari_canny: float,
    robust_force_closure: float,
    width: float,
    contacts_obj: np.ndarray,
    T_world_tip: np.ndarray,
    R_world_obj: np.ndarray,
) -> np.ndarray:
    """One candidate's features (:data:`FEATURE_NAMES`).

    Parameters
    ----------
    gravity_resistance : float
        J of the gravity metric for the object's resting pose, N (inf: cannot resist).
    ferrari_canny, robust_force_closure : float
    width : float
        Contact distance, m.
    contacts_obj : (2, 3) float
        The contacts, m, object frame (relative to the object's origin).
    T_world_tip : (4, 4) float
        The tip pose in the world.
    R_world_obj : (3, 3) float
        The object's orientation in the world.

    Returns
    -------
    (17,) float32
        valid (1), the gravity load ratio ``m g / J`` (capped at 10; 0 when J is infinite),
        Ferrari-Canny / 0.02 (capped at 1), robust force closure, width / 0.075 m, the approach
        (tip z) and closing (tip y) axes in the world, the contacts in decimetres along world
        axes.

    Examples
    --------
    >>> f = grasp_features(0.981, 0.01, 0.5, 0.03, np.zeros((2, 3)), np.eye(4), np.eye(3))
    >>> [round(float(v), 3) for v in f[:5]]
    [1.0, 2.5, 0.5, 0.5, 0.4]
    """
    weight = MODEL_MASS * STANDARD_GRAVITY
    scores = (gravity_resistance, ferrari_canny, robust_force_closure)
    features = [m.feature(v, weight) for m, v in zip(REGISTRY.values(), scores, strict=True)]
    contacts = np.asarray(contacts_obj, dtype=float) @ np.asarray(R_world_obj).T
    out = np.concatenate(
        [
            [1.0, *features, width / WIDTH_SCALE],
            T_world_tip[:3, 2],
            T_world_tip[:3, 1],
            contacts[0] * 10,
            contacts[1] * 10,
        ]
    ).astype(np.float32)
    assert out.shape == (len(FEATURE_NAMES),)
    return out
