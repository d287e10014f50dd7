"""The tasks the scale-out commands distribute: one object each, seeded from its arguments.

- :func:`warm_object`: fill the on-disk caches of one object (its fitted collision compound and
  its scored candidates), what the env otherwise computes on first use.
- :func:`scene_rows`: ``trials`` seeded scenes of one object in SawyerGrasp-v0 (resting pose,
  place, yaw, mass, friction, finger force, calibration error), and in each every offered
  candidate tried once from the same settled state: one row per (scene, candidate).
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from sawyer_grasp_env.candidates import CandidateBudget
from sawyer_grasp_env.sim.config import ENV_PROFILE

if TYPE_CHECKING:
    from sawyer_grasp_env.config import PoseCue

#: Bump when a row's meaning changes (stored in the dataset manifest).
ROW_VERSION = 2
#: Episodes per shard of a dataset made with ``--episodes``.
EPISODES_PER_SHARD = 10


def scene_seed(seed: int, object_index: int, trial: int) -> int:
    """The reset seed of trial ``trial`` of object ``object_index`` (independent of workers).

    >>> scene_seed(0, 3, 1) == scene_seed(0, 3, 1) != scene_seed(0, 3, 2)
    True
    """
    state = np.random.SeedSequence([seed, object_index, trial]).generate_state(2)
    return (int(state[0]) >> 1) << 32 | int(state[1])  # < 2**63: fits an int64 column


def warm_object(objects: str, index: int, budget: CandidateBudget) -> dict[str, Any]:
    """Compute (or find) object ``index`` of ``objects``' collision compound and candidates.

    Returns
    -------
    dict
        ``object`` (file stem), ``candidates`` (count, 0 when the object is left out),
        ``excluded`` (the reason, or ""), ``seconds``.
    """
    from sawyer_grasp_env.candidates import load_object_mesh, object_candidates, object_files
    from sawyer_grasp_env.sim.collision_shape import collision_shape
    from sawyer_grasp_env.sim.config import SimConfig
    from sawyer_grasp_env.sim.process import cache_dir

    path = object_files(objects)[index]
    start = time.perf_counter()
    try:
        mesh = load_object_mesh(path)
        cands = object_candidates(mesh, budget)
    except ValueError as err:  # unreadable, outside the gripper's range, no approach
        return {"object": path.stem, "candidates": 0, "excluded": str(err), "seconds": 0.0}
    collision_shape(mesh, cache_dir(), SimConfig().decomposition, _vhacd_client())
    return {
        "object": path.stem,
        "candidates": len(cands.width),
        "excluded": "",
        "seconds": time.perf_counter() - start,
    }


def _vhacd_client() -> Any:
    """A headless PyBullet client when V-HACD must stand in for a missing CoACD, else None."""
    import importlib.util

    if importlib.util.find_spec("coacd") is not None:
        return None
    import pybullet
    from pybullet_utils.bullet_client import BulletClient

    return BulletClient(connection_mode=pybullet.DIRECT)


def row_schema(pose_cue: str = "none") -> Any:
    """The pyarrow schema of a :func:`scene_rows` shard.

    Rows tried with the camera's aim (``pose_cue="camera"``) have one more column,
    ``residual``: the tip-frame residual (6 numbers, action units, clipped to [-1, 1]) each
    candidate was tried with; ``T_world_tip`` stays the pose as offered.
    """
    import pyarrow as pa

    from analytic_planner.features import FEATURE_NAMES

    mat = pa.list_(pa.float64(), 16)
    schema = pa.schema(
        [
            ("object", pa.string()),
            ("object_index", pa.int32()),
            ("mesh_hash", pa.string()),
            ("trial", pa.int32()),
            ("seed", pa.int64()),
            ("slot", pa.int32()),
            ("candidate", pa.int32()),
            ("T_world_tip", mat),
            ("T_world_obj", mat),
            ("T_obj_tip", mat),
            ("gravity_resistance", pa.float64()),
            ("ferrari_canny", pa.float64()),
            ("robust_force_closure", pa.float64()),
            ("width", pa.float64()),
            ("features", pa.list_(pa.float32(), len(FEATURE_NAMES))),
            ("extents", pa.list_(pa.float64(), 3)),
            ("lifted", pa.bool_()),
            ("placed_upright", pa.bool_()),
            ("success", pa.bool_()),
            ("failure", pa.string()),
            ("collided_before_closing", pa.bool_()),
            ("slip", pa.float64()),
        ]
    )
    if pose_cue == "camera":
        schema = schema.append(pa.field("residual", pa.list_(pa.float64(), 6)))
    return schema


def scene_rows(
    objects: str,
    index: int,
    trials: int,
    top_k: int,
    seed: int,
    place: bool,
    profile: str = ENV_PROFILE.name,
    sim_params: str | None = None,
    pose_cue: str = "none",
    candidate_rounds: int = CandidateBudget.rounds,
) -> tuple[dict[str, list[Any]], str]:
    """Rows of ``trials`` scenes of object ``index`` (trial ``t`` reset with
    :func:`scene_seed`); every offered candidate tried once in each."""
    scenes: list[tuple[int, int, int | None]] = [
        (t, scene_seed(seed, index, t), index) for t in range(trials)
    ]
    return scenes_rows(
        objects, scenes, top_k, place, profile, sim_params, pose_cue, candidate_rounds
    )


def episode_rows(
    objects: str,
    first: int,
    count: int,
    top_k: int,
    seed: int,
    place: bool,
    profile: str = ENV_PROFILE.name,
    sim_params: str | None = None,
    pose_cue: str = "none",
    candidate_rounds: int = CandidateBudget.rounds,
) -> tuple[dict[str, list[Any]], str]:
    """Rows of the evaluation episodes ``first .. first + count - 1`` (episode ``i`` reset
    with seed ``seed + i`` and its drawn object, as :func:`agents.evaluate.evaluate` runs
    them); every offered candidate tried once in each."""
    scenes: list[tuple[int, int, int | None]] = [
        (i, seed + i, None) for i in range(first, first + count)
    ]
    return scenes_rows(
        objects, scenes, top_k, place, profile, sim_params, pose_cue, candidate_rounds
    )


def scenes_rows(
    objects: str,
    scenes: list[tuple[int, int, int | None]],
    top_k: int,
    place: bool,
    profile: str = ENV_PROFILE.name,
    sim_params: str | None = None,
    pose_cue: str = "none",
    candidate_rounds: int = CandidateBudget.rounds,
) -> tuple[dict[str, list[Any]], str]:
    """Every offered candidate of each scene tried once from the scene's settled state.

    Parameters
    ----------
    scenes : list of (trial, reset seed, object index or None)
        None: the object the seed draws.
    profile : {"fast", "reference"}
        The physics profile (:func:`sawyer_grasp_env.sim.config.physics_profile`; the
        environment's by default).
    sim_params : str or None
        A ``sim-params.yaml`` of ``sawyer-grasp calibrate``: the fitted physics
        (:meth:`sawyer_grasp_env.config.EnvConfig.calibrated`).
    pose_cue : {"none", "camera"}
        ``"camera"``: each candidate is tried aimed where the wrist camera sees the object
        (the residual ``corrected:`` policies act with, :attr:`SawyerGraspEnv.camera_residuals`),
        from the same scenes as without it (the camera draws from a child generator).
    candidate_rounds : int
        The objects' candidate rounds at most (:attr:`EnvConfig.candidate_rounds`).

    Returns
    -------
    columns : dict of str to list
        The :func:`row_schema` columns.
    note : str
        Why there are no rows ("" when there are some).
    """
    from sawyer_grasp_common.errors import InputError
    from sawyer_grasp_env.config import EnvConfig
    from sawyer_grasp_env.env import SawyerGraspEnv
    from sawyer_grasp_env.sim.config import SimConfig, physics_profile

    cfg = EnvConfig(
        objects=objects,
        top_k=top_k,
        place=place,
        eager_check_limit=0,
        sim=SimConfig(physics=physics_profile(profile)),
        sim_params=sim_params,
        pose_cue=cast("PoseCue", pose_cue),
        candidate_rounds=candidate_rounds,
    )
    env = SawyerGraspEnv(cfg)
    cols: dict[str, list[Any]] = {name: [] for name in row_schema(pose_cue).names}
    try:
        for trial, s, index in scenes:
            try:
                _, info = env.reset(seed=s, options={"object": index})
            except InputError as err:
                return cols, str(err)
            for name, value in _scene_columns(env, info, trial, s).items():
                cols[name].extend(value)
    finally:
        env.close()
    return cols, "" if cols["object"] else "no candidate was offered in any scene"


def _scene_columns(env: Any, info: dict[str, Any], trial: int, seed: int) -> dict[str, list[Any]]:
    from sawyer_grasp_env.sim.collision_shape import mesh_digest

    mesh = env.simulator.mesh
    digest = mesh_digest(mesh)  # once per scene, not per slot
    aimed = env.config.pose_cue == "camera"
    # float32 as a policy's action carries it, so that evaluate meets exactly these residuals
    residuals = np.clip(env.camera_residuals, -1.0, 1.0).astype(np.float32) if aimed else None
    cols: dict[str, list[Any]] = {}
    for slot, offered in enumerate(env.offered):
        residual = None if residuals is None else residuals[slot]
        outcome = env.simulate_candidate(slot, residual)
        values = {
            "object": info["object"],
            "object_index": info["object_index"],
            "mesh_hash": digest,
            "trial": trial,
            "seed": seed,
            "slot": slot,
            "candidate": offered["index"],
            "T_world_tip": offered["T_world_tip"].ravel().tolist(),
            "T_world_obj": env.true_object_pose.ravel().tolist(),
            "T_obj_tip": offered["T_obj_tip"].ravel().tolist(),
            "features": offered["features"].tolist(),
            "extents": mesh.extents.tolist(),
            "lifted": bool(outcome.lifted),
            "placed_upright": outcome.placed_upright,
            "success": env.is_success(outcome),
            "failure": outcome.failure.value if outcome.failure else None,
            "collided_before_closing": bool(outcome.collided_before_closing),
            "slip": float(outcome.slip),
        }
        if residual is not None:
            values["residual"] = residual.astype(float).tolist()
        for key in ("gravity_resistance", "ferrari_canny", "robust_force_closure", "width"):
            values[key] = float(offered[key])
        for key, value in values.items():
            cols.setdefault(key, []).append(value)
    return cols
