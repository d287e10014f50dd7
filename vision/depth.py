"""Depth images to points: pinhole intrinsics and back-projection (pure numpy).

Camera frame: OpenCV's (x right, y down, z forward along the optical axis), metres. A depth
image holds the z of each pixel's point in that frame (what RealSense reports), NaN or 0 where
the sensor has no value.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sawyer_grasp_common.errors import InputError


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics of a depth image.

    Attributes
    ----------
    width, height : int
        Pixels.
    fx, fy : float
        Focal lengths, pixels.
    cx, cy : float
        Principal point, pixels (the centre of pixel (0, 0) is (0, 0)).
    """

    width: int = 640
    height: int = 480
    fx: float = 385.0
    fy: float = 385.0
    cx: float = 319.5
    cy: float = 239.5

    def __post_init__(self) -> None:
        if self.width < 1 or self.height < 1 or self.fx <= 0 or self.fy <= 0:
            raise InputError(f"intrinsics need positive size and focal lengths, got {self}")

    @property
    def vertical_fov(self) -> float:
        """Vertical field of view, degrees."""
        return float(np.degrees(2 * np.arctan(self.height / (2 * self.fy))))

    @classmethod
    def d435(cls) -> Intrinsics:
        """A RealSense D435's depth stream at 640 x 480: fx = fy of about 385 px is what
        ``rs-enumerate-devices -c`` typically reports for that mode (a 75 x 64 degree view)."""
        return cls()

    @classmethod
    def d435_424(cls) -> Intrinsics:
        """A D435's 424 x 240 depth mode (the 848 x 480 view binned by two): fx = fy of about
        223 px, from the datasheet's 87 degree horizontal field of view. A quarter of the
        640 x 480 image's pixels (what a per-episode check needs), at 2.2 mm per pixel at 0.5 m.
        """
        return cls(width=424, height=240, fx=223.0, fy=223.0, cx=211.5, cy=119.5)


def backproject(depth: np.ndarray, K: Intrinsics, T_world_cam: np.ndarray) -> np.ndarray:
    """World points of a depth image's valid pixels.

    Parameters
    ----------
    depth : (height, width) float
        z in the camera frame, m; NaN, inf or <= 0 where there is no value.
    T_world_cam : (4, 4) float
        Camera pose in the world (OpenCV camera axes).

    Returns
    -------
    (n, 3) float
        Points in the world frame, m, in row-major pixel order.

    Raises
    ------
    InputError
        The image's shape is not the intrinsics', or no pixel holds a value.

    Examples
    --------
    >>> K = Intrinsics(width=3, height=1, fx=1.0, fy=1.0, cx=1.0, cy=0.0)
    >>> backproject(np.array([[2.0, 2.0, np.nan]]), K, np.eye(4)).tolist()
    [[-2.0, 0.0, 2.0], [0.0, 0.0, 2.0]]
    """
    z = np.asarray(depth, dtype=np.float64)
    if z.shape != (K.height, K.width):
        raise InputError(f"depth image must be {K.height} x {K.width}, got shape {z.shape}")
    valid = np.isfinite(z) & (z > 0)
    if not valid.any():
        raise InputError("the depth image has no valid pixel (all NaN, zero or infinite)")
    v, u = np.nonzero(valid)
    zc = z[valid]
    p_cam = np.stack([(u - K.cx) * zc / K.fx, (v - K.cy) * zc / K.fy, zc], axis=1)
    T = np.asarray(T_world_cam, dtype=np.float64)
    return np.asarray(p_cam @ T[:3, :3].T + T[:3, 3])


def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray | None = None) -> np.ndarray:
    """(4, 4) camera pose (OpenCV axes) at ``eye`` looking at ``target``; image "up" toward
    ``up`` (default world +z).

    >>> T = look_at(np.array([0.0, 0, 1]), np.zeros(3), np.array([0.0, 1, 0]))
    >>> (np.round(T[:3, 2], 6) + 0.0).tolist(), (np.round(T[:3, 1], 6) + 0.0).tolist()
    ([0.0, 0.0, -1.0], [0.0, -1.0, 0.0])
    """
    eye, target = np.asarray(eye, dtype=float), np.asarray(target, dtype=float)
    z = target - eye
    z /= np.linalg.norm(z)
    up = np.array([0.0, 0.0, 1.0]) if up is None else np.asarray(up, dtype=float)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-9:
        raise InputError("the camera's up vector is parallel to its viewing direction")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.stack([x, y, z], axis=1)
    T[:3, 3] = eye
    return T
