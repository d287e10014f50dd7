"""Score grasps with every metric at once (what ``sawyer-grasp score`` prints)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import trimesh

from analytic_planner._types import FloatArray
from analytic_planner.config import GraspConfig
from analytic_planner.contact_batch import ContactBatch
from analytic_planner.ferrari import batch_ferrari_canny
from analytic_planner.gravity import batch_gravity_resistance
from analytic_planner.robust import robust_force_closure


@dataclass(frozen=True)
class Scores:
    """All metrics of a batch of two-contact grasps, each an (n,) array.

    Attributes
    ----------
    width : metres between the contacts.
    force_closure : bool.
    gravity_resistance : newtons (lower is better; inf when infeasible).
    ferrari_canny : exact hull epsilon.
    ferrari_canny_mc : the handout's Monte Carlo LQ form.
    robust_force_closure, robust_force_closure_stderr : probability and its standard error.
    """

    width: FloatArray
    force_closure: np.ndarray
    gravity_resistance: FloatArray
    ferrari_canny: FloatArray
    ferrari_canny_mc: FloatArray
    robust_force_closure: FloatArray
    robust_force_closure_stderr: FloatArray


def score_grasps(
    mesh: trimesh.Trimesh,
    points: FloatArray,
    normals: FloatArray,
    *,
    rng: np.random.Generator,
    config: GraspConfig | None = None,
    tip_poses: FloatArray | None = None,
    mc_samples: int = 1000,
    stage: Callable[[str], None] | None = None,
    contacts: ContactBatch | None = None,
) -> Scores:
    """Every metric of every grasp; random draws (Monte Carlo, robust) come from ``rng``.

    The metrics share one :class:`~analytic_planner.contact_batch.ContactBatch` (frames, grasp
    map, its SVD and force closure built once); the scores are those of the one-metric
    functions, bit for bit.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        The object (for robust force closure).
    points, normals : (n, 2, 3) float
        Contacts and outward normals, object frame.
    tip_poses : (n, 4, 4) float, optional
        Used by the ``"pose"`` robust disturbance.
    mc_samples : int
        Unit wrenches of the Monte Carlo Ferrari-Canny; 0 leaves it out (NaN), for callers
        that keep only the exact form.
    stage : callable, optional
        Called with each metric's name before it is computed (a progress bar's hook).
    contacts : ContactBatch, optional
        The batch of these ``points`` and ``normals`` under ``config``, when the caller keeps
        one for more metrics (per-pose gravity, say); built here otherwise.
    """
    cfg = config or GraspConfig()
    say = stage or (lambda name: None)
    mc_rng, robust_rng = rng.spawn(2)
    say("robust force closure")
    rfc = robust_force_closure(mesh, points, normals, cfg, rng=robust_rng, tip_poses=tip_poses)
    batch = ContactBatch(points, normals, cfg) if contacts is None else contacts
    say("force closure")
    closure = batch.force_closure
    say("gravity resistance")
    gravity = batch_gravity_resistance(batch)
    say("Ferrari-Canny")
    epsilon = batch_ferrari_canny(batch)
    say("Ferrari-Canny Monte Carlo")
    if mc_samples == 0:
        epsilon_mc = np.full(len(batch), np.nan)
    else:
        epsilon_mc = batch_ferrari_canny(
            batch, method="monte_carlo", n_samples=mc_samples, rng=mc_rng
        )
    return Scores(
        width=np.linalg.norm(points[:, 1] - points[:, 0], axis=-1),
        force_closure=closure,
        gravity_resistance=gravity,
        ferrari_canny=epsilon,
        ferrari_canny_mc=epsilon_mc,
        robust_force_closure=rfc.probability,
        robust_force_closure_stderr=rfc.stderr,
    )
