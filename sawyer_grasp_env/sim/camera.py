"""The simulated cameras over the Sawyer's table (PyBullet's TinyRenderer, headless): one module
for every image the simulator and the env take.

- the RGB-D camera of perception and the pose cue (:class:`CameraConfig`, :func:`render_depth`,
  :func:`add_noise`);
- the env's observation depth image (:func:`overhead_depth`) and its ``render()`` picture
  (:func:`scene_view`);
- the attempt's frames: a view of the scene and a close-up of the pads (:func:`side_view`,
  :func:`close_up`).

The RGB-D camera's images follow a RealSense D435's depth stream: 640 x 480 pinhole intrinsics
(:meth:`vision.depth.Intrinsics.d435`), depth as z in OpenCV camera axes (m), and optionally
its noise: Gaussian depth error of RMS ``z^2 s / (f B)`` (Intel's depth RMS formula for a
stereo pair of baseline B = 50 mm at subpixel accuracy s = 0.08 px; Grunnet-Jepsen et al.,
"Tuning depth cameras for best performance", Intel 2019), pixels missing at random, and pixels
missing along depth edges (the stereo pair's occlusion shadows).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from vision.depth import Intrinsics, look_at

CameraMount = Literal["wrist", "head"]


@dataclass(frozen=True)
class CameraConfig:
    """Where the camera is and how its depth is corrupted.

    Attributes
    ----------
    mount : {"wrist", "head"}
        ``wrist``: the hand camera with the arm in a viewing pose, ``wrist_height`` above the
        table looking straight down at the workspace centre; ``head``: the head camera,
        at ``head_eye`` (robot base frame) looking at the workspace centre.
    intrinsics : Intrinsics
    wrist_height : float
        m above the table.
    head_eye : (3,) float
        m, robot base frame.
    noise : bool
        Add the D435's depth noise and missing pixels.
    subpixel, baseline : float
        Stereo matching accuracy (px) and baseline (m) of the noise model.
    dropout : float
        Fraction of pixels missing at random.
    edge_jump, edge_dropout : float
        Pixels next to a depth jump larger than ``edge_jump`` (m) go missing with probability
        ``edge_dropout``.
    near, far : float
        Clipping planes, m.
    """

    mount: CameraMount = "wrist"
    intrinsics: Intrinsics = field(default_factory=Intrinsics.d435)
    wrist_height: float = 0.45
    head_eye: tuple[float, float, float] = (0.1, 0.0, 0.55)
    noise: bool = True
    subpixel: float = 0.08
    baseline: float = 0.05
    dropout: float = 0.01
    edge_jump: float = 0.01
    edge_dropout: float = 0.5
    near: float = 0.1
    far: float = 3.0


def camera_pose(cfg: CameraConfig, target: np.ndarray) -> np.ndarray:
    """(4, 4) camera pose (OpenCV axes) in the world for a workspace centre ``target``."""
    target = np.asarray(target, dtype=float)
    if cfg.mount == "wrist":  # straight down, image up toward the robot's +x
        eye = target + np.array([0.0, 0.0, cfg.wrist_height])
        return look_at(eye, target, up=np.array([1.0, 0, 0]))
    return look_at(np.asarray(cfg.head_eye, dtype=float), target)


def render_depth(client: Any, cfg: CameraConfig, T_world_cam: np.ndarray) -> np.ndarray:
    """(height, width) float: the noiseless depth image (z in camera axes, m; NaN beyond far)."""
    K = cfg.intrinsics
    eye = T_world_cam[:3, 3]
    view = client.computeViewMatrix(
        cameraEyePosition=eye.tolist(),
        cameraTargetPosition=(eye + T_world_cam[:3, 2]).tolist(),
        cameraUpVector=(-T_world_cam[:3, 1]).tolist(),
    )
    proj = client.computeProjectionMatrixFOV(
        fov=K.vertical_fov, aspect=K.width / K.height, nearVal=cfg.near, farVal=cfg.far
    )
    _, _, _, zbuf, _ = client.getCameraImage(
        K.width, K.height, view, proj, renderer=client.ER_TINY_RENDERER
    )
    d = np.asarray(zbuf, dtype=np.float64).reshape(K.height, K.width)
    z = cfg.far * cfg.near / (cfg.far - (cfg.far - cfg.near) * d)
    z[d >= 1.0 - 1e-9] = np.nan
    return z


def add_noise(depth: np.ndarray, cfg: CameraConfig, rng: np.random.Generator) -> np.ndarray:
    """The depth image with the D435's noise and missing pixels (NaN)."""
    z = np.array(depth, dtype=np.float64)
    sigma = z**2 * cfg.subpixel / (cfg.intrinsics.fx * cfg.baseline)
    z = z + rng.normal(size=z.shape) * np.nan_to_num(sigma)
    jump = np.zeros(z.shape, dtype=bool)
    finite = np.nan_to_num(depth, nan=cfg.far)
    jump[:, 1:] |= np.abs(np.diff(finite, axis=1)) > cfg.edge_jump
    jump[1:, :] |= np.abs(np.diff(finite, axis=0)) > cfg.edge_jump
    lost = (rng.uniform(size=z.shape) < cfg.dropout) | (
        jump & (rng.uniform(size=z.shape) < cfg.edge_dropout)
    )
    z[lost] = np.nan
    return z


# ----------------------------------------------------------------------------- pictures
def side_view(client: Any, target: np.ndarray, width: int = 480, height: int = 360) -> np.ndarray:
    """(height, width, 3) uint8 image looking at ``target`` from the front left, above the table."""
    eye = (target[0] + 0.55, target[1] - 0.75, target[2] + 0.45)
    look = (target[0], target[1] - 0.05, target[2] + 0.08)
    return _rgb(client, eye, look, (width, height), far=4.0)


def close_up(client: Any, target: np.ndarray, width: int = 480, height: int = 360) -> np.ndarray:
    """(height, width, 3) uint8 image of ``target`` (the pads) from 25 cm, front left and a
    little above: where the pads touch the object is visible."""
    eye = (target[0] + 0.12, target[1] - 0.2, target[2] + 0.08)
    return _rgb(client, eye, tuple(target), (width, height), far=4.0)


def scene_view(client: Any, target: np.ndarray, width: int, height: int) -> np.ndarray:
    """(height, width, 3) uint8: the env's ``render()`` picture of ``target`` (the believed
    object position) from the front left."""
    eye = (target[0] + 0.5, target[1] - 0.7, target[2] + 0.45)
    return _rgb(client, eye, tuple(target), (width, height), far=2.0)


def overhead_depth(client: Any, target: np.ndarray, size: int) -> np.ndarray:
    """(size, size, 1) float32: the env's observation depth image, 60 cm above ``target``
    looking down, metric depth divided by the far plane (2 m), clipped to [0, 1]."""
    near, far = 0.05, 2.0
    eye = (target[0], target[1], target[2] + 0.6)
    _, zbuf = _render(client, eye, tuple(target), (1, 0, 0), size, size, near, far)
    z = np.asarray(zbuf, dtype=np.float64).reshape(size, size)
    metric = far * near / (far - (far - near) * z)
    return np.clip(metric / far, 0.0, 1.0).astype(np.float32)[:, :, None]


def _rgb(
    client: Any,
    eye: tuple[float, ...],
    target: tuple[float, ...],
    size: tuple[int, int],
    far: float,
) -> np.ndarray:
    """(height, width, 3) uint8 picture, z up, of ``size`` (width, height) pixels."""
    width, height = size
    rgba, _ = _render(client, eye, target, (0, 0, 1), width, height, 0.05, far)
    return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3]


def _render(
    client: Any,
    eye: tuple[float, ...],
    target: tuple[float, ...],
    up: tuple[float, ...],
    width: int,
    height: int,
    near: float,
    far: float,
) -> tuple[Any, Any]:
    """RGBA and z-buffer of a 45 degree pinhole at ``eye`` looking at ``target``."""
    view = client.computeViewMatrix(
        cameraEyePosition=eye, cameraTargetPosition=target, cameraUpVector=up
    )
    proj = client.computeProjectionMatrixFOV(
        fov=45, aspect=width / height, nearVal=near, farVal=far
    )
    _, _, rgba, zbuf, _ = client.getCameraImage(
        width, height, view, proj, renderer=client.ER_TINY_RENDERER
    )
    return rgba, zbuf
