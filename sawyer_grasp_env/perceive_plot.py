"""The picture of a perceived scene: the depth image, and the object's points from above with
the fitted and the true footprints."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from sawyer_grasp_common.errors import InputError


def _footprint(T: np.ndarray, sides: np.ndarray) -> np.ndarray:
    """(5, 2) corners (closed) of a footprint of ``sides`` centred at T's origin along its x, y."""
    a, b = sides[0] / 2, sides[1] / 2
    corners = np.array([[-a, -b, 0], [a, -b, 0], [a, b, 0], [-a, b, 0], [-a, -b, 0]])
    return np.asarray((corners @ T[:3, :3].T + T[:3, 3])[:, :2])


def perception_png(result: Any, path: Path) -> None:
    """Write the two panels of ``result`` (a :class:`SceneResult`) as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.5))
    shown = left.imshow(result.depth, cmap="viridis")
    left.set_title(f"depth image ({result.scene}, seed {result.seed}; missing pixels white)")
    left.axis("off")
    fig.colorbar(shown, ax=left, fraction=0.035, label="depth (m)")
    seen = result.perception
    h = seen.plane.height(seen.points)
    mm = 1000.0
    dots = right.scatter(
        seen.points[:, 0] * mm, seen.points[:, 1] * mm, c=h * mm, s=2, cmap="plasma"
    )
    fig.colorbar(dots, ax=right, fraction=0.035, label="height above the table (mm)")
    try:
        box = seen.box
    except InputError:  # not a box, and too little of a top face to fit one: none drawn
        box = None
    if box is not None:
        est = _footprint(box.T_world_box, box.size)
        right.plot(est[:, 0] * mm, est[:, 1] * mm, color="tab:green", lw=2, label="fitted box")
    truth = result.truth
    if result.scene == "cube":
        T_true = np.array(truth["T_world_obj"])
        centre = np.eye(4)
        centre[:3, :3], centre[:3, 3] = T_true[:3, :3], np.asarray(truth["position_m"])
        real = _footprint(centre, np.asarray(truth["size_m"]))
        right.plot(real[:, 0] * mm, real[:, 1] * mm, "k--", lw=1, label="true footprint")
    err = result.errors
    right.set_title(
        f"errors: size {err['size_m'] * mm:.1f} mm, position {err['position_m'] * mm:.1f} mm, "
        f"yaw {err['yaw_deg']:.1f} deg"
    )
    right.set_xlabel("x (mm, robot base frame)")
    right.set_ylabel("y (mm)")
    right.set_aspect("equal")
    right.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
