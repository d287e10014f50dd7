"""Headless camera images of the scene (PyBullet's TinyRenderer)."""

from __future__ import annotations

from typing import Any

import numpy as np


def side_view(client: Any, target: np.ndarray, width: int = 480, height: int = 360) -> np.ndarray:
    """(height, width, 3) uint8 image looking at ``target`` from the front left, above the table."""
    eye = (target[0] + 0.55, target[1] - 0.75, target[2] + 0.45)
    return _image(client, eye, (target[0], target[1] - 0.05, target[2] + 0.08), width, height)


def close_up(client: Any, target: np.ndarray, width: int = 480, height: int = 360) -> np.ndarray:
    """(height, width, 3) uint8 image of ``target`` (the pads) from 25 cm, front left and a
    little above: where the pads touch the object is visible."""
    eye = (target[0] + 0.12, target[1] - 0.2, target[2] + 0.08)
    return _image(client, eye, tuple(target), width, height)


def _image(
    client: Any, eye: tuple[float, ...], target: tuple[float, ...], width: int, height: int
) -> np.ndarray:
    view = client.computeViewMatrix(
        cameraEyePosition=eye, cameraTargetPosition=target, cameraUpVector=(0, 0, 1)
    )
    proj = client.computeProjectionMatrixFOV(
        fov=45, aspect=width / height, nearVal=0.05, farVal=4.0
    )
    _, _, rgba, _, _ = client.getCameraImage(
        width, height, view, proj, renderer=client.ER_TINY_RENDERER
    )
    return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3]
