"""The picture of a calibration: predicted against real success, and the profile likelihoods."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from sawyer_grasp_env.calibrate.fit import HALF_CHI2_95


def draw_calibration(result: Any, config: Any, path: str | Path) -> None:
    """Two panels to ``path`` (PNG): each grasp's held-out predicted success (leave one grasp
    out) before and after the fit against its real success rate; and each fitted parameter's
    profile likelihood across its bounds, the 95% threshold drawn."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cv = result.cross_validation[0]
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.6))
    real = result.observations.rates
    a.plot([0, 1], [0, 1], color="0.7", lw=1)
    a.scatter(
        real,
        cv.predicted_before,
        marker="o",
        facecolors="none",
        edgecolors="0.45",
        label=f"before (defaults): MAE {cv.before.mae:.2f}",
    )
    a.scatter(
        real,
        cv.predicted_after,
        marker="o",
        color="tab:blue",
        label=f"after (held-out fit): MAE {cv.after.mae:.2f}",
    )
    a.set(
        xlabel="real success rate",
        ylabel="predicted success (leave one grasp out)",
        xlim=(-0.03, 1.03),
        ylim=(-0.03, 1.03),
        title="predicted vs real success",
    )
    a.legend(loc="upper left", fontsize=8)
    for prof, p in zip(result.profiles, config.space.varied, strict=True):
        u = (prof.values - p.lower) / (p.upper - p.lower)
        drop = prof.data_only.max() - prof.data_only
        style = "-" if prof.identified else ":"
        b.plot(u, drop, style, label=prof.name + ("" if prof.identified else " (not identified)"))
    b.axhline(HALF_CHI2_95, color="0.5", lw=1, ls="--")
    b.text(
        0.01,
        HALF_CHI2_95 + 0.1,
        "95% (each interval adds its surrogate noise)",
        color="0.4",
        fontsize=8,
    )
    b.set(
        xlabel="parameter, scaled to its bounds (0 = lower, 1 = upper)",
        ylabel="log-likelihood below the best",
        title="profile likelihoods (data only)",
    )
    top = max(
        4.0,
        float(np.nanmax([(pr.data_only.max() - pr.data_only).max() for pr in result.profiles]))
        * 0.5,
    )
    b.set_ylim(-0.1, min(top, 20.0))
    b.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(str(path), format="png", dpi=110)
    plt.close(fig)
