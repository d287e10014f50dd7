"""SawyerGrasp-v0: choose among metric-ranked grasp candidates and learn residual pose offsets.

Each episode puts one object of the configured set in a random stable resting pose at a random
place in the workspace; the analytic planner's candidates for that object (computed once per
object and cached on disk) are moved into the world, those that would hit the table or whose
grasp sequence the robot's motion check refuses (:mod:`robot_core.feasibility`, the rule the
planner, the executor and the real-robot replay share) are dropped, and the best ``top_k`` by
the configured metric are offered. The
action picks one (and, in the residual modes, offsets its tip pose); the Sawyer executes it in
PyBullet and the episode ends after ``max_attempts`` attempts or the first success.

Observation (``obs_mode="state"``, a flat float32 Box; ``"depth"`` adds an image, Dict space):
``top_k`` slots of 17 numbers, best candidate first, then 8 object numbers:

===========  =====================================================================================
slot index   meaning
===========  =====================================================================================
0            valid (1) or empty slot (0; all its other numbers are 0)
1            gravity resistance score ``m g / J`` (0 when J is infinite; 1 for a load carried by
             normal forces alone); J from the analytic metric
2            Ferrari-Canny epsilon / 0.02 (clipped to 1)
3            robust force closure probability
4            grasp width / 0.075 m
5-7          approach direction (tip z axis), world frame
8-10         closing axis (tip y axis), world frame
11-13        first contact minus the believed object position, world frame, in decimetres
14-16        second contact likewise
===========  =====================================================================================

then: object extents (3, decimetres), believed object position relative to the workspace centre
(3, decimetres), cos and sin of the believed yaw. With ``pose_cue="camera"``, then ``top_k``
times 6 numbers (per slot, the tip-frame residual, in action units, that aims it where the wrist
camera sees the object; 0 for an empty slot or an untrusted fit) and 2 (the fit is trusted, its
RMSE in mm): :mod:`sawyer_grasp_env.pose_cue`.

Action (``action_mode``): ``"select_residual"``: Box(-1, 1, (K + 6,)); argmax of the first K
picks the candidate, the last 6 are a tip-frame offset (translation times
``residual_translation``, rotation vector times ``residual_rotation``). ``"select"``:
Discrete(K), with :meth:`SawyerGraspEnv.action_masks` for MaskablePPO. ``"residual"``:
Box(-1, 1, (6,)) applied to the top candidate. Picking an empty slot is a failed attempt.

``reset(seed=s, options={"object": i})`` puts object ``i`` of the set (an index or a file stem)
in the scene instead of a drawn one (what per-object datasets use); ``info["object_index"]`` is the
object's index either way.

Reward (the weights are ``EnvConfig.reward``, :class:`sawyer_grasp_env.reward.RewardConfig`):
+1 for a lift, +0.5 more for an upright placement (when ``place``), -0.1 when the arm cannot
reach the pose or the slot is empty, -0.05 when the open gripper hit the object on the way in;
``info["reward_terms"]`` holds the terms and they sum to the reward.
"""

from __future__ import annotations

import itertools
import math
import os
import sys
import warnings
from collections.abc import Iterator
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from scipy.spatial.transform import Rotation

from analytic_planner.ranking import rank_order
from robot_core.outcome import AttemptOutcome, Failure
from sawyer_grasp_common.errors import InputError
from sawyer_grasp_env.actions import ActionCodec
from sawyer_grasp_env.candidates import (
    ObjectCandidates,
    load_object_mesh,
    object_candidates,
    object_files,
)
from sawyer_grasp_env.config import EnvConfig
from sawyer_grasp_env.observation import (
    BOUND,
    candidate_features,
    cue_numbers,
    object_numbers,
    state_observation,
    state_size,
)
from sawyer_grasp_env.pose_cue import SLOT_CUE, CameraEstimate
from sawyer_grasp_env.reward import is_success, reward_terms


class SawyerGraspEnv(gym.Env[Any, Any]):
    """The Gymnasium environment; see the module docstring for spaces and rewards.

    Parameters
    ----------
    config : EnvConfig, optional
    render_mode : {"rgb_array", "human"}, optional
    **overrides
        Fields of :class:`EnvConfig` (so ``gym.make("SawyerGrasp-v0", top_k=4)`` works).
    """

    # gymnasium declares metadata an instance attribute with a class-level default
    metadata: dict[str, Any] = {"render_modes": ["rgb_array", "human"], "render_fps": 4}  # noqa: RUF012

    def __init__(
        self, config: EnvConfig | None = None, render_mode: str | None = None, **overrides: Any
    ) -> None:
        import dataclasses

        base = config or EnvConfig()
        self.config = (dataclasses.replace(base, **overrides) if overrides else base).calibrated()
        if render_mode not in (None, "rgb_array", "human"):
            raise InputError(f"render_mode must be None, rgb_array or human, got {render_mode!r}")
        self.render_mode = render_mode
        self._files = object_files(self.config.objects)
        k = self.config.top_k
        state = spaces.Box(-BOUND, BOUND, (self._state_size(),), np.float32)
        if self.config.obs_mode == "depth":
            d = self.config.depth_size
            self.observation_space: spaces.Space[Any] = spaces.Dict(
                {"state": state, "depth": spaces.Box(0.0, 1.0, (d, d, 1), np.float32)}
            )
        else:
            self.observation_space = state
        self.codec = ActionCodec(self.config.action_mode, k)
        self.action_space: spaces.Space[Any] = self.codec.space()
        self._sims: dict[int, Any] = {}
        self._meshes: dict[int, Any] = {}
        self._cands: dict[int, ObjectCandidates] = {}
        self._current: int | None = None
        self._ended = False  # the episode terminated: step() needs a reset() first
        self._closed = False
        self._pose = 0  # stable-pose index of the current episode
        self._slots: list[np.ndarray] = []
        self._slot_info: list[dict[str, Any]] = []
        self._seen = CameraEstimate(None, math.nan, "no episode yet")
        #: objects of the set the gripper cannot grasp at all, by index, with the reason
        self.excluded: dict[int, str] = {}
        if len(self._files) <= self.config.eager_check_limit:
            for idx in range(len(self._files)):
                self._graspable(idx)
            self._require_some_graspable()

    # ------------------------------------------------------------------ gymnasium API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        if seed is not None and (not isinstance(seed, int | np.integer) or seed < 0):
            raise InputError(f"seed must be a whole number >= 0 or None, got {seed!r}")
        super().reset(seed=seed)
        self._closed = False
        rng = self.np_random
        cfg = self.config
        if options and options.get("object") is not None:
            idx = self._object_option(options["object"])
        else:
            idx = self._draw_object(rng)
        sim = self._simulator(idx)
        cands = self._cands[idx]
        pose = int(rng.choice(len(cands.stable_probs), p=cands.stable_probs))
        yaw = float(rng.uniform(-math.pi, math.pi))
        x, y = rng.uniform(*cfg.workspace_x), rng.uniform(*cfg.workspace_y)
        T_place = np.eye(4)
        T_place[:3, :3] = Rotation.from_rotvec([0, 0, yaw]).as_matrix()
        T_place[:3, 3] = (x, y, cfg.sim.table_height + 5e-4)
        T_true = sim.place_object(
            T_place @ cands.stable_poses[pose],
            mass=float(rng.uniform(*cfg.mass_range)),
            lateral_friction=float(rng.uniform(*cfg.friction_range)),
            grip_force=float(rng.uniform(*cfg.grip_force_range)),
        )
        self._T_true = T_true
        self._T_believed = self._belief(T_true, rng)
        self._current = idx
        self._pose = pose
        self._attempts = 0
        self._ended = False
        self._select_candidates()
        if cfg.pose_cue == "camera":
            from sawyer_grasp_env.pose_cue import camera_estimate

            # a child generator: the camera's draws leave the episode's stream as without it
            self._seen = camera_estimate(sim, self._T_believed, cfg.cue, rng.spawn(1)[0])
        return self._observation(), {
            "object": self._files[idx].stem,
            "object_index": idx,
            "candidates": len(self._slots),
        }

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        from gymnasium.error import ResetNeeded

        if self._closed:
            raise ResetNeeded("the environment is closed: call reset() to start again")
        if self._current is None:
            raise ResetNeeded("call reset() before step()")
        if self._ended:
            raise ResetNeeded("the episode has terminated: call reset() before step()")
        choice, residual = self.codec.decode(action)
        sim = self._sims[self._current]
        self._attempts += 1
        info: dict[str, Any] = {"chosen": choice}
        if choice >= len(self._slots):
            terms = reward_terms(None, self.config.reward)
            info.update(failure=Failure.INVALID_CANDIDATE.value, lift_height=0.0)
            success = False
        else:
            T = self._slots[choice] @ self._residual_transform(residual)
            outcome = sim.execute(T, T_world_obj=self._T_believed)
            terms = reward_terms(outcome, self.config.reward)
            success = self.is_success(outcome)
            info.update(
                failure=outcome.failure.value if outcome.failure else None,
                lift_height=0.0 if not math.isfinite(outcome.min_height) else outcome.min_height,
                scores=self._slot_info[choice],
            )
        reward = float(sum(terms.values()))
        terminated = success or self._attempts >= self.config.max_attempts
        self._ended = terminated
        info.update(is_success=success, reward_terms=terms, attempts=self._attempts)
        return self._observation(), reward, terminated, False, info

    def is_success(self, outcome: AttemptOutcome) -> bool:
        """Whether an attempt's outcome is this env's success: lifted, and placed upright
        when the env places (:func:`sawyer_grasp_env.reward.is_success`)."""
        return is_success(outcome, self.config.place)

    def simulate_candidate(self, k: int, residual: np.ndarray | None = None) -> AttemptOutcome:
        """Try offered candidate ``k`` (with a tip-frame ``residual`` in the action's units)
        from the current episode's state, without counting an attempt or ending the episode:
        every attempt starts from the same settled state, so :meth:`step` choosing ``k`` gets
        the same outcome. What an oracle needs.

        Raises
        ------
        InputError
            No episode yet, or ``k`` is not an offered slot.
        """
        if self._current is None:
            raise InputError("call reset() before simulate_candidate()")
        if not 0 <= k < len(self._slots):
            raise InputError(f"candidate must be 0..{len(self._slots) - 1}, got {k}")
        r = np.zeros(6) if residual is None else np.asarray(residual, dtype=float)
        outcome: AttemptOutcome = self._sims[self._current].execute(
            self._slots[k] @ self._residual_transform(r), T_world_obj=self._T_believed
        )
        return outcome

    @property
    def offered(self) -> list[dict[str, Any]]:
        """The candidates of this episode, best first, as offered in the observation's slots:
        ``index`` (into the object's cached candidates), the three scores (gravity resistance
        for this episode's resting pose, N), ``width`` (m), ``T_world_tip`` ((4, 4), under the
        believed object pose), ``T_obj_tip`` ((4, 4), the candidate in the object frame) and
        ``features`` (the slot's numbers).
        """
        return [dict(info) for info in self._slot_info]

    @property
    def camera_residuals(self) -> np.ndarray:
        """(n, 6) float: per offered candidate, the residual (action units, unclipped) that aims
        it where the wrist camera sees the object (``pose_cue="camera"``); zeros when the
        camera's fit is not trusted."""
        from sawyer_grasp_env.pose_cue import tip_offsets

        if self.config.pose_cue != "camera":
            raise InputError("camera_residuals needs EnvConfig(pose_cue='camera')")
        if self._seen.T_world_obj is None or not self._slot_info:
            return np.zeros((len(self._slot_info), SLOT_CUE))
        cfg = self.config
        return tip_offsets(
            self._T_believed,
            self._seen.T_world_obj,
            np.array([o["T_obj_tip"] for o in self._slot_info]),
            cfg.residual_translation,
            cfg.residual_rotation,
        )

    @property
    def true_object_pose(self) -> np.ndarray:
        """(4, 4) float: where this episode's object really rests (the observation carries the
        believed pose, off by the calibration error)."""
        if self._current is None:
            raise InputError("call reset() before true_object_pose")
        return np.array(self._T_true)

    @property
    def simulator(self) -> Any:
        """The GraspSimulator of this episode's object."""
        if self._current is None:
            raise InputError("call reset() before simulator")
        return self._sims[self._current]

    def action_masks(self) -> np.ndarray:
        """(K,) bool: which candidate slots hold a candidate (for MaskablePPO)."""
        mask = np.zeros(self.config.top_k, dtype=bool)
        mask[: len(self._slots)] = True
        return mask

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array" or self._current is None:
            return None
        return self._camera(*self.config.render_size, depth=False)

    def close(self) -> None:
        for sim in self._sims.values():
            sim.close()
        self._sims.clear()
        self._current, self._closed = None, True

    # ------------------------------------------------------------------ internals
    def _draw_object(self, rng: np.random.Generator) -> int:
        """An object index drawn uniformly from the whole set, drawn again while the object is
        ungraspable: the draws an episode consumes do not depend on which objects earlier
        episodes happened to check, so a seeded reset is the same after any history."""
        while True:
            idx = int(rng.integers(len(self._files)))
            if self._graspable(idx):
                return idx
            self._require_some_graspable()

    def _object_option(self, which: Any) -> int:
        """The object ``reset(options={"object": ...})`` names: an index into the set or a
        file stem, in place of the seeded draw (the pose, calibration and dynamics draws
        follow from the seed as usual)."""
        names = [f.stem for f in self._files]
        if isinstance(which, str) and which in names:
            idx = names.index(which)
        elif isinstance(which, (int, np.integer)) and 0 <= int(which) < len(self._files):
            idx = int(which)
        else:
            raise InputError(
                f"options['object'] must be an index 0..{len(self._files) - 1} or a file stem "
                f"of {self.config.objects!r}, got {which!r}"
            )
        if not self._graspable(idx):
            raise InputError(f"{self._files[idx]} cannot be grasped: {self.excluded[idx]}")
        return idx

    def _graspable(self, idx: int) -> bool:
        """Whether the object has any collision-free candidate; the first check computes (or
        loads) its candidates and warns once, naming it, when it has none."""
        if idx in self.excluded:
            return False
        if idx in self._cands:
            self._cands[idx] = self._cands.pop(idx)  # most recently used last
            self._meshes[idx] = self._meshes.pop(idx)
            return True
        try:
            mesh = load_object_mesh(self._files[idx])
        except ValueError as err:  # unreadable
            if not self.config.skip_unreadable:
                raise InputError(
                    f"{err} (an unreadable mesh of the object set: without --stop-on-bad, or "
                    "with EnvConfig(skip_unreadable=True), such files are left out)"
                ) from None
            return self._exclude(idx, err)
        self._announce_first_use(idx, mesh)
        try:
            self._cands[idx] = object_candidates(
                mesh, self.config.candidate_pairs, self.config.sim.gripper
            )
        except ValueError as err:  # too large or small, no collision-free approach
            return self._exclude(idx, err)
        self._meshes[idx] = mesh
        self._forget_objects(keep=idx)
        return True

    def _announce_first_use(self, idx: int, mesh: Any) -> None:
        """One line on stderr (terminal or not) before an object's first-use work: what is
        built and roughly how long it takes. Nothing when both are cached."""
        from sawyer_grasp_env.candidates import candidates_cached
        from sawyer_grasp_env.sim.collision_shape import is_cached
        from sawyer_grasp_env.sim.process import cache_dir

        work = []
        if not is_cached(mesh, cache_dir(), self.config.sim.decomposition):
            work.append(
                "its collision shape (CoACD: 13 s median for a random_urdfs object, 1 s-2.5 min)"
            )
        if not candidates_cached(mesh, self.config.candidate_pairs, self.config.sim.gripper):
            work.append("its grasp candidates (1-3 s)")
        if work:
            print(
                f"SawyerGrasp-v0: first use of {self._files[idx].name}: building "
                f"{' and '.join(work)}; cached in {cache_dir()} ('sawyer-grasp candidates "
                "--objects SET --workers N' builds them all ahead, in parallel)",
                file=sys.stderr,
                flush=True,
            )

    def _forget_objects(self, keep: int) -> None:
        """Drop the least recently used objects' meshes and candidates beyond
        ``max_cached_objects`` (never ``keep`` nor the current episode's object); a later draw
        reads them again from the disk cache."""
        for old in list(self._cands):
            if len(self._cands) <= self.config.max_cached_objects:
                break
            if old not in (keep, self._current):
                del self._cands[old], self._meshes[old]

    def _exclude(self, idx: int, err: Exception) -> bool:
        self.excluded[idx] = str(err)
        warnings.warn(f"SawyerGrasp-v0: leaving out {self._files[idx]}: {err}", stacklevel=4)
        return False

    def _require_some_graspable(self) -> None:
        if len(self.excluded) == len(self._files):
            reasons = "; ".join(f"{self._files[i].name}: {r}" for i, r in self.excluded.items())
            raise InputError(
                f"no object of {self.config.objects!r} can be grasped by the gripper ({reasons})"
            )

    def _simulator(self, idx: int) -> Any:
        """The object's simulator; at most ``max_simulators`` are kept (least recently used
        closed first), so a large object set does not keep a PyBullet client per object."""
        if idx in self._sims:
            self._sims[idx] = self._sims.pop(idx)  # most recently used last
        while len(self._sims) >= self.config.max_simulators and idx not in self._sims:
            oldest = next(iter(self._sims))
            self._sims.pop(oldest).close()
        if idx not in self._sims:
            import dataclasses

            from sawyer_grasp_env.sim import GraspSimulator

            if not self._graspable(idx):
                raise InputError(f"{self._files[idx]} cannot be grasped: {self.excluded[idx]}")
            mesh = self._meshes[idx]
            sim_cfg = dataclasses.replace(self.config.sim, place=self.config.place)
            # "human" opens the PyBullet window where there is a display to open it on
            gui = self.render_mode == "human" and bool(os.environ.get("DISPLAY"))
            cameras = (
                self.render_mode is not None
                or self.config.obs_mode == "depth"
                or self.config.pose_cue == "camera"
            )
            self._sims[idx] = GraspSimulator(mesh, sim_cfg, gui=gui, visuals=cameras)
        return self._sims[idx]

    def _belief(self, T_true: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """The episode's believed object pose: the simulator's calibration-error model
        (:mod:`sawyer_grasp_env.belief`) with this config's sigmas."""
        from sawyer_grasp_env.belief import draw_error, offset_pose

        return offset_pose(T_true, draw_error(rng, self.config.pose_noise, self.config.yaw_noise))

    def _select_candidates(self) -> None:
        """World poses of the best ``top_k`` feasible candidates under the believed pose."""
        from analytic_planner.candidates import clears_table
        from analytic_planner.config import TABLE_MARGIN

        assert self._current is not None
        c, sim, cfg = self._cands[self._current], self._sims[self._current], self.config
        T_world = self._T_believed @ c.T_obj_tip
        spec = cfg.sim.gripper  # the simulated gripper's slot, as the candidates were planned
        downward = T_world[:, 2, 2] < -0.2  # approach from above the horizon
        gravity = c.pose_gravity_resistance[self._pose]  # for this episode's resting pose
        order = rank_order(
            gravity, c.ferrari_canny, c.robust_force_closure, cfg.metric, cfg.weights
        )
        # the planner's table check, each grasp with its own width, asked in ranking order
        # only as far as the slots need (a few dozen of the thousands of candidates)
        eligible = (
            int(i)
            for i in order
            if downward[i]
            and c.force_closure[i]
            and clears_table(
                spec,
                float(c.width[i]),
                T_world[i : i + 1],
                travel=cfg.sim.sequence.pregrasp_offset,
                table_z=cfg.sim.table_height,
                margin=TABLE_MARGIN,
            )[0]
        )
        self._slots, self._slot_info = [], []
        for i in self._first_feasible(sim, T_world, eligible):
            self._slots.append(T_world[i])
            self._slot_info.append(
                {
                    "index": i,
                    "gravity_resistance": float(gravity[i]),
                    "ferrari_canny": float(c.ferrari_canny[i]),
                    "robust_force_closure": float(c.robust_force_closure[i]),
                    "width": float(c.width[i]),
                    "T_world_tip": T_world[i],
                    "T_obj_tip": c.T_obj_tip[i],
                    "features": candidate_features(c, gravity, i, T_world[i], self._T_believed),
                }
            )

    def _first_feasible(self, sim: Any, T_world: np.ndarray, eligible: Iterator[int]) -> list[int]:
        """The first ``top_k`` of ``eligible`` (candidate indices, best first) the executor will
        try: their sequences pass the motion check (under the believed object pose, as the
        attempt is aimed) and, as the attempt's first step, the simulated arm's inverse
        kinematics reaches the pre-grasp.

        The motion checks run for twice the open slots at a time (one batch, at about the cost
        of one check); the pre-grasp reach is asked, in ranking order, of those that pass until
        the slots are full: the same candidates as asking each in turn."""
        from robot_core.sequence import grasp_sequence

        need, tolerance = self.config.top_k, self.config.sim.ik_tolerance
        kept: list[int] = []
        while len(kept) < need:
            batch = list(itertools.islice(eligible, 2 * (need - len(kept))))
            if not batch:
                break
            if sim.cfg.check_motion:
                seqs = [
                    grasp_sequence(T_world[i], sim.cfg.motion, place=sim.cfg.place) for i in batch
                ]
                verdicts = sim.feasibility_many(seqs, self._T_believed)
                batch = [i for i, v in zip(batch, verdicts, strict=True) if v.ok]
            for i in batch:
                if sim.pregrasp_reach(T_world[i]) <= tolerance:
                    kept.append(i)
                    if len(kept) == need:
                        break
        return kept

    def _state_size(self) -> int:
        return state_size(self.config.top_k, self.config.pose_cue == "camera")

    def _observation(self) -> Any:
        cfg = self.config
        assert self._current is not None
        centre = np.array(
            [np.mean(cfg.workspace_x), np.mean(cfg.workspace_y), cfg.sim.table_height]
        )
        objects = object_numbers(self._meshes[self._current].extents, self._T_believed, centre)
        cue = None
        if cfg.pose_cue == "camera":
            seen = self._seen
            cue = cue_numbers(self.camera_residuals, seen.valid, seen.rmse, cfg.top_k, cfg.cue.clip)
        slots = [info["features"] for info in self._slot_info]
        obs = state_observation(slots, cfg.top_k, objects, cue)
        if cfg.obs_mode == "depth":
            d = cfg.depth_size
            return {"state": obs, "depth": self._camera(d, d, depth=True)}
        return obs

    def _residual_transform(self, r: np.ndarray) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = Rotation.from_rotvec(r[3:] * self.config.residual_rotation).as_matrix()
        T[:3, 3] = r[:3] * self.config.residual_translation
        return T

    def _camera(self, width: int, height: int, depth: bool) -> np.ndarray:
        assert self._current is not None
        sim = self._sims[self._current]
        c = sim.client
        target = self._T_believed[:3, 3]
        if depth:  # overhead
            eye, up = (target[0], target[1], target[2] + 0.6), (1, 0, 0)
        else:
            eye, up = (target[0] + 0.5, target[1] - 0.7, target[2] + 0.45), (0, 0, 1)
        view = c.computeViewMatrix(
            cameraEyePosition=eye, cameraTargetPosition=tuple(target), cameraUpVector=up
        )
        near, far = 0.05, 2.0
        proj = c.computeProjectionMatrixFOV(fov=45, aspect=width / height, nearVal=near, farVal=far)
        _, _, rgba, zbuf, _ = c.getCameraImage(
            width, height, view, proj, renderer=c.ER_TINY_RENDERER
        )
        if not depth:
            return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3]
        z = np.asarray(zbuf, dtype=np.float64).reshape(height, width)
        metric = far * near / (far - (far - near) * z)
        return np.clip(metric / far, 0.0, 1.0).astype(np.float32)[:, :, None]
