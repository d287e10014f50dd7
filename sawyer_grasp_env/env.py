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
RMSE in mm): :mod:`sawyer_grasp_env.pose_cue`. With ``slot_model``, then ``top_k`` numbers: the
success model's P(success) of each offered slot (0 for an empty slot).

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

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from scipy.spatial.transform import Rotation

from robot_core.outcome import AttemptOutcome, Failure
from sawyer_grasp_common.errors import InputError
from sawyer_grasp_env.actions import ActionCodec
from sawyer_grasp_env.candidates import DROP_HEIGHT
from sawyer_grasp_env.config import EnvConfig
from sawyer_grasp_env.objects import ObjectSet
from sawyer_grasp_env.observation import (
    BOUND,
    cue_numbers,
    object_numbers,
    state_observation,
    state_size,
)
from sawyer_grasp_env.offer import offer, offer_model_inputs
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
        self.objects = ObjectSet(self.config)
        self._slot_model = _load_slot_model(self.config.slot_model)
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
        self._current: int | None = None
        self._ended = False  # the episode terminated: step() needs a reset() first
        self._closed = False
        self._pose = 0  # stable-pose index of the current episode
        self._slots: list[np.ndarray] = []
        self._slot_info: list[dict[str, Any]] = []
        self._seen = CameraEstimate(None, math.nan, "no episode yet")
        self._slot_success = np.zeros(0)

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
            idx = self.objects.named(options["object"])
        else:
            idx = self.objects.draw(rng)
        sim = self.objects.simulator(idx, self.render_mode)
        cands = self.objects.candidates[idx]
        pose = int(rng.choice(len(cands.stable_probs), p=cands.stable_probs))
        yaw = float(rng.uniform(-math.pi, math.pi))
        x, y = rng.uniform(*cfg.workspace_x), rng.uniform(*cfg.workspace_y)
        T_place = np.eye(4)
        T_place[:3, :3] = Rotation.from_rotvec([0, 0, yaw]).as_matrix()
        T_place[:3, 3] = (x, y, cfg.sim.table_height + DROP_HEIGHT)
        T_true = sim.place_object(
            T_place @ cands.stable_poses[pose],
            mass=float(rng.uniform(*cfg.mass_range)),
            lateral_friction=float(rng.uniform(*cfg.friction_range)),
            grip_force=float(rng.uniform(*cfg.grip_force_range)),
        )
        self._T_true = T_true
        self._T_believed = self._belief(T_true, rng)
        self._current = self.objects.current = idx
        self._pose = pose
        self._attempts = 0
        self._ended = False
        self._select_candidates()
        if cfg.pose_cue == "camera":
            from sawyer_grasp_env.pose_cue import camera_estimate

            # a child generator: the camera's draws leave the episode's stream as without it
            self._seen = camera_estimate(sim, self._T_believed, cfg.cue, rng.spawn(1)[0])
        return self._observation(), {
            "object": self.objects.files[idx].stem,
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
        sim = self.objects.sims[self._current]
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
        outcome: AttemptOutcome = self.objects.sims[self._current].execute(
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
    def slot_success(self) -> np.ndarray:
        """(n,) float: the ``slot_model``'s P(success) of each offered candidate (zeros
        without a slot model)."""
        return self._slot_success.copy()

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
        return self.objects.sims[self._current]

    def action_masks(self) -> np.ndarray:
        """(K,) bool: which candidate slots hold a candidate (for MaskablePPO)."""
        mask = np.zeros(self.config.top_k, dtype=bool)
        mask[: len(self._slots)] = True
        return mask

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array" or self._current is None:
            return None
        from sawyer_grasp_env.sim.camera import scene_view

        client = self.objects.sims[self._current].client
        return scene_view(client, self._T_believed[:3, 3], *self.config.render_size)

    @property
    def excluded(self) -> dict[int, str]:
        """Objects of the set the gripper cannot grasp at all, by index, with the reason."""
        return self.objects.excluded

    def close(self) -> None:
        self.objects.close()
        self._current, self._closed = None, True

    # ------------------------------------------------------------------ internals
    def _belief(self, T_true: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """The episode's believed object pose: the simulator's calibration-error model
        (:mod:`sawyer_grasp_env.belief`) with this config's sigmas."""
        from sawyer_grasp_env.belief import draw_error, offset_pose

        return offset_pose(T_true, draw_error(rng, self.config.pose_noise, self.config.yaw_noise))

    def _select_candidates(self) -> None:
        """The episode's offer: the best ``top_k`` feasible candidates under the believed pose
        (:func:`sawyer_grasp_env.offer.offer`)."""
        assert self._current is not None
        c, sim = self.objects.candidates[self._current], self.objects.sims[self._current]
        self._slot_info = offer(c, sim, self._T_believed, self._pose, self.config)
        self._slots = [info["T_world_tip"] for info in self._slot_info]
        if self._slot_model is not None and self._slot_info:
            inputs = offer_model_inputs(
                self._slot_model, self._slot_info, sim.mesh, self.config.sim.gripper
            )
            self._slot_success = self._slot_model.predict(inputs)
        else:
            self._slot_success = np.zeros(len(self._slot_info))

    def _state_size(self) -> int:
        cfg = self.config
        return state_size(cfg.top_k, cfg.pose_cue == "camera", cfg.slot_model is not None)

    def _observation(self) -> Any:
        cfg = self.config
        assert self._current is not None
        centre = np.array(
            [np.mean(cfg.workspace_x), np.mean(cfg.workspace_y), cfg.sim.table_height]
        )
        extents = self.objects.meshes[self._current].extents
        objects = object_numbers(extents, self._T_believed, centre)
        cue = None
        if cfg.pose_cue == "camera":
            seen = self._seen
            cue = cue_numbers(self.camera_residuals, seen.valid, seen.rmse, cfg.top_k, cfg.cue.clip)
        slots = [info["features"] for info in self._slot_info]
        success = self._slot_success if cfg.slot_model is not None else None
        obs = state_observation(slots, cfg.top_k, objects, cue, success)
        if cfg.obs_mode == "depth":
            from sawyer_grasp_env.sim.camera import overhead_depth

            client = self.objects.sims[self._current].client
            depth = overhead_depth(client, self._T_believed[:3, 3], cfg.depth_size)
            return {"state": obs, "depth": depth}
        return obs

    def _residual_transform(self, r: np.ndarray) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = Rotation.from_rotvec(r[3:] * self.config.residual_rotation).as_matrix()
        T[:3, 3] = r[:3] * self.config.residual_translation
        return T


def _load_slot_model(path: str | None) -> Any:
    """The ``slot_model`` config's success model (None: none)."""
    if path is None:
        return None
    from analytic_planner.learned import load_model

    return load_model(path)
