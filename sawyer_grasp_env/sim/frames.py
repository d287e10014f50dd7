"""Image strips of simulated attempts (pre-grasp, closed, held, placed), as PNG files."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from analytic_planner.outputs import atomic_outputs
from sawyer_grasp_env.sim.execute import GraspSimulator


def write_frame_strips(
    sim: GraspSimulator,
    poses: list[np.ndarray],
    widths: list[float],
    folder: Path,
    name: str,
    seed: int,
) -> list[Path]:
    """One image strip per grasp: its first attempt (drawn from ``[seed, i]``) replayed with
    the camera on, as ``folder/<name>-grasp<i>.png``. Returns the files written."""
    written = []
    for i, (T, w) in enumerate(zip(poses, widths, strict=True)):
        sim.record_frames(True)
        outcome = sim.attempt(T, np.random.default_rng([seed, i]), planned_width=w)
        frames = sim.frames()
        sim.record_frames(False)
        verdict = (
            "lifted"
            if outcome.lifted
            else f"failed: {outcome.failure.value if outcome.failure else ''}"
        )
        path = folder / f"{name}-grasp{i}.png"
        with atomic_outputs() as out:
            draw_strip(frames, f"{name} grasp {i}: {verdict}", out.path(path))
        written.append(path)
    return written


def draw_strip(frames: list[tuple[str, np.ndarray]], title: str, path: Path) -> None:
    """The frames side by side; an attempt that stopped before its first frame (unreachable)
    gets a panel saying so."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = max(1, len(frames))
    fig, axes = plt.subplots(1, n, figsize=(3.2 * n, 2.8), squeeze=False)
    try:
        for ax, (label, image) in zip(axes[0], frames, strict=False):
            ax.imshow(image)
            ax.set_title(label, fontsize=9)
        if not frames:
            axes[0][0].text(
                0.5,
                0.5,
                "no frames: the attempt stopped\nbefore the pre-grasp",
                ha="center",
                va="center",
            )
        for ax in axes[0]:
            ax.axis("off")
        fig.suptitle(title, fontsize=10)
        fig.tight_layout()
        fig.savefig(path, dpi=90, format="png")
    finally:
        plt.close(fig)
