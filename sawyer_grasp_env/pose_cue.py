"""The camera's view of the calibration error: what a residual policy can see of it.

The env's tip poses go to the world through the believed object pose (the AR tag's, off by the
calibration error; :class:`~sawyer_grasp_env.config.EnvConfig` ``pose_noise``, ``yaw_noise``).
Nothing in the candidate slots tells how far off it is, so a residual policy has nothing to
correct from. With ``pose_cue="camera"`` the env looks once per episode, at reset, with the wrist
camera held ``wrist_height`` above the believed object position (a D435's 424 x 240 depth
mode, its noise on; :mod:`sawyer_grasp_env.sim.camera`), segments the object
(:func:`vision.pipeline.perceive`) and refines the tag's pose on its points by planar ICP
(:func:`vision.register.refine_on_table`). The observation then carries, for each offered slot,
the residual (in the action's units) that moves the slot's tip from where the tag puts it to
where the camera puts it (:func:`tip_offsets`), and the fit's quality.

This is the vision module's estimate beside the tag's, in the frame the residual acts in; the
camera has its own error (about 1-2 mm and under a degree on the bundled meshes, README "Seeing
the object"), and some shapes register badly (nearly symmetric ones), so a policy has to learn how
far to follow it. A fit whose RMSE exceeds ``max_rmse``, or no fit at all, gives a cue of zeros
and ``valid`` 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from sawyer_grasp_common.errors import InputError
from sawyer_grasp_env.sim.camera import CameraConfig, add_noise, camera_pose, render_depth
from vision.depth import Intrinsics
from vision.segment import SegmentConfig

#: Numbers per offered slot: the tip-frame residual (3 translation, 3 rotation, action units).
SLOT_CUE = 6
#: Numbers after the slots: the fit is trusted (1) or not (0), and its RMSE in millimetres.
OBJECT_CUE = 2


def _cue_camera() -> CameraConfig:
    return CameraConfig(intrinsics=Intrinsics.d435_424())


def _cue_segmentation() -> SegmentConfig:
    # the table fills most of a view centred on the object: 60 RANSAC draws miss it with a
    # probability below 1e-6 even at half the points on it (0.5^3 per draw)
    return SegmentConfig(plane_iterations=60)


@dataclass(frozen=True)
class CueConfig:
    """How the env looks at the object for the pose cue.

    Attributes
    ----------
    camera : CameraConfig
        The wrist camera (``wrist_height`` above the believed object position, looking down).
    segment : SegmentConfig
        Table and object segmentation.
    max_rmse : float
        A fit with a larger trimmed RMSE is not trusted, m.
    clip : float
        Each cue number is clipped to [-clip, clip] (action units: 1 is the residual's reach).
    """

    camera: CameraConfig = field(default_factory=_cue_camera)
    segment: SegmentConfig = field(default_factory=_cue_segmentation)
    max_rmse: float = 0.003
    clip: float = 3.0

    def __post_init__(self) -> None:
        if not (self.max_rmse > 0 and self.clip > 0):
            raise InputError(
                f"max_rmse and clip must be > 0, got {self.max_rmse!r} and {self.clip!r}"
            )


@dataclass(frozen=True)
class CameraEstimate:
    """The camera's estimate of the object pose.

    Attributes
    ----------
    T_world_obj : (4, 4) float or None
        The refined pose, world frame; None when there is no trusted fit.
    rmse : float
        The fit's trimmed RMSE, m (NaN without a fit).
    note : str
        Why there is no trusted fit ("" when there is).
    """

    T_world_obj: np.ndarray | None
    rmse: float
    note: str = ""

    @property
    def valid(self) -> bool:
        """A trusted fit."""
        return self.T_world_obj is not None


def camera_estimate(
    sim: Any, T_believed: np.ndarray, cfg: CueConfig, rng: np.random.Generator
) -> CameraEstimate:
    """Look at the simulator's object from above the believed pose and refine that pose.

    Parameters
    ----------
    sim : GraspSimulator
        Built with visuals (the camera sees visual shapes only).
    T_believed : (4, 4) float
        The tag's pose of the object, world frame.
    rng : numpy.random.Generator
        The depth noise, the plane fit and the ICP's subsampling.
    """
    from vision.pipeline import perceive
    from vision.register import refine_on_table

    target = np.array([T_believed[0, 3], T_believed[1, 3], sim.cfg.table_height])
    T_cam = camera_pose(cfg.camera, target)
    depth = render_depth(sim.client, cfg.camera, T_cam)
    if cfg.camera.noise:
        depth = add_noise(depth, cfg.camera, rng)
    try:
        seen = perceive(
            depth, cfg.camera.intrinsics, T_cam, rng, centre=target, box=False, cfg=cfg.segment
        )
        fit = refine_on_table(seen.points, sim.mesh, seen.plane, T_believed, T_cam[:3, 3], rng)
    except InputError as err:
        return CameraEstimate(None, math.nan, str(err))
    if not fit.rmse <= cfg.max_rmse:
        return CameraEstimate(None, fit.rmse, f"fit RMSE {1000 * fit.rmse:.1f} mm")
    return CameraEstimate(fit.T_world_obj, fit.rmse)


def tip_offsets(
    T_believed: np.ndarray,
    T_seen: np.ndarray,
    T_obj_tip: np.ndarray,
    translation: float,
    rotation: float,
) -> np.ndarray:
    """The residual that moves each tip from the believed object pose to the seen one.

    A slot's tip is aimed at ``T_believed @ T_obj_tip``; the env applies a residual ``r`` as
    ``T_believed @ T_obj_tip @ D(r)`` with ``D``'s translation ``r[:3] * translation`` and
    rotation vector ``r[3:] * rotation`` (tip frame). The ``r`` returned makes that
    ``T_seen @ T_obj_tip``.

    Parameters
    ----------
    T_believed, T_seen : (4, 4) float
        Object poses, world frame.
    T_obj_tip : (k, 4, 4) float
        The slots' tip poses, object frame.
    translation, rotation : float
        The residual's reach (m, rad per unit).

    Returns
    -------
    (k, 6) float
        Translation then rotation, action units (unclipped).

    Examples
    --------
    >>> T_tip = np.eye(4)[None]
    >>> seen = np.eye(4); seen[0, 3] = 0.01
    >>> tip_offsets(np.eye(4), seen, T_tip, 0.02, 0.26).round(3).tolist()
    [[0.5, 0.0, 0.0, 0.0, 0.0, 0.0]]
    """
    tips = np.asarray(T_obj_tip, dtype=np.float64)
    error = np.linalg.inv(np.asarray(T_believed, dtype=np.float64)) @ np.asarray(T_seen)
    D = np.linalg.inv(tips) @ error @ tips
    rotvec = Rotation.from_matrix(D[:, :3, :3]).as_rotvec()
    return np.concatenate([D[:, :3, 3] / translation, rotvec / rotation], axis=1)
