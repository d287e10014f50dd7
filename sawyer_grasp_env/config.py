"""Configuration of the SawyerGrasp-v0 environment (one frozen dataclass)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Literal

from analytic_planner.ranking import RankMetric
from sawyer_grasp_common.errors import InputError
from sawyer_grasp_env.candidates import CandidateBudget
from sawyer_grasp_env.pose_cue import CueConfig
from sawyer_grasp_env.reward import RewardConfig
from sawyer_grasp_env.sim.config import ENV_PROFILE, SimConfig

ActionMode = Literal["select_residual", "select", "residual"]
ObsMode = Literal["state", "depth"]
PoseCue = Literal["none", "camera"]


@dataclass(frozen=True)
class EnvConfig:
    """What the environment offers the policy and how it randomizes the world.

    Attributes
    ----------
    objects : str
        ``"bundled"`` (pawn, nozzle, cube), a directory of mesh files, or ``"random_urdfs"`` /
        ``"random_urdfs:train"`` / ``"random_urdfs:test"`` (pybullet_data's 1,000 procedural
        objects with KukaDiverseObject's split: a directory name ending in 0 is a test object);
        ``"random_urdfs:train:60"`` is the split's first 60 objects by name.
    top_k : int
        Candidates offered per episode (K).
    metric : str
        Ranking of the candidates: the planner's ranking (``--metric``), through the same
        function (:func:`analytic_planner.ranking.rank_order`).
    weights : (3,) float
        Weights of gravity, Ferrari-Canny and robust force closure for ``"combined"``.
    action_mode : {"select_residual", "select", "residual"}
    obs_mode : {"state", "depth"}
        ``"depth"`` adds a ``depth_size``-square overhead depth image (Dict observation).
    pose_cue : {"none", "camera"}
        ``"camera"``: the observation also carries the wrist camera's view of the calibration
        error, per slot the residual that aims its tip where the camera sees the object
        (:mod:`sawyer_grasp_env.pose_cue`), looked at once per episode.
    cue : CueConfig
        The camera and the fit's trust threshold of ``pose_cue="camera"``.
    slot_model : str or None
        A success-model file of ``sawyer-grasp predictor`` (``"shipped"``: the shipped one):
        the observation also carries, per slot, the model's P(success) of the offered
        candidate (with what the pads meet, for a geometry model), so that a policy sees what
        the model ranks with. None: not carried.
    reward : RewardConfig
        The reward's weights.
    max_attempts : int
        Attempts per episode; the object is re-settled between them.
    place : bool
        Also place the object; +0.5 reward for placing it upright.
    residual_translation : float
        Largest residual offset of the tip along each tip axis, m.
    residual_rotation : float
        Largest residual rotation about each tip axis, rad.
    workspace_x, workspace_y : (2,) float
        Range of the object's position on the table, m (robot base frame).
    pose_noise, yaw_noise : float
        Standard deviation of the believed-pose error (m per table axis, rad): what the robot
        thinks versus where the object is (the observation carries the belief).
    friction_range, mass_range, grip_force_range : (2,) float
        Uniform ranges of the object's friction, its mass (kg) and the finger force (N).
    eager_check_limit : int
        Object sets this small are checked for graspable objects when the env is built (a set
        with none is a ValueError then); larger ones object by object on first draw.
    candidate_pairs, candidate_rounds, candidates_per_pose : int
        How an object's cached candidates are drawn (:class:`sawyer_grasp_env.candidates.
        CandidateBudget`, :attr:`candidate_budget`): contact pairs per round, and rounds at
        most, drawn until each likely resting pose has ``candidates_per_pose`` candidates that
        approach from above, are in force closure and clear the table.
        ``candidate_rounds=1`` gives the candidates of the tables measured before refills.
    max_simulators : int
        PyBullet clients kept at once (one per object; the least recently used is closed).
    max_cached_objects : int
        Objects whose mesh and candidates are kept in memory (least recently used dropped
        first and read again from the disk cache when drawn again), so that memory does not
        grow with the size of the object set.
    skip_unreadable : bool
        Leave an unreadable mesh file of the set out with a warning naming it (default), or
        raise a ValueError naming it.
    render_size : (2,) int
        Width and height of ``render()`` images, pixels.
    depth_size : int
        Side of the depth image, pixels.
    sim : SimConfig
        Physics and motion of the attempts (``place`` is taken from this config's ``place``);
        the fast physics profile by default (:data:`sawyer_grasp_env.sim.config.ENV_PROFILE`),
        ``SimConfig()`` for the reference.
    sim_params : str or None
        A ``sim-params.yaml`` of ``sawyer-grasp calibrate``: the environment runs with the
        fitted physics (:meth:`calibrated`).
    """

    objects: str = "bundled"
    top_k: int = 8
    metric: RankMetric = "robust_force_closure"
    weights: tuple[float, float, float] = (1.0, 1.0, 1.0)
    action_mode: ActionMode = "select_residual"
    obs_mode: ObsMode = "state"
    pose_cue: PoseCue = "none"
    cue: CueConfig = field(default_factory=CueConfig)
    slot_model: str | None = None
    reward: RewardConfig = field(default_factory=RewardConfig)
    max_attempts: int = 1
    place: bool = False
    residual_translation: float = 0.02
    residual_rotation: float = 0.2617993877991494
    workspace_x: tuple[float, float] = (0.55, 0.75)
    workspace_y: tuple[float, float] = (-0.15, 0.15)
    pose_noise: float = 0.005
    yaw_noise: float = 0.035
    friction_range: tuple[float, float] = (0.4, 0.6)
    mass_range: tuple[float, float] = (0.2, 0.3)
    grip_force_range: tuple[float, float] = (18.0, 20.0)
    candidate_pairs: int = CandidateBudget.pairs
    candidate_rounds: int = CandidateBudget.rounds
    candidates_per_pose: int = CandidateBudget.per_pose
    eager_check_limit: int = 16
    skip_unreadable: bool = True
    max_simulators: int = 4
    max_cached_objects: int = 64
    render_size: tuple[int, int] = (320, 240)
    depth_size: int = 64
    sim: SimConfig = field(default_factory=lambda: SimConfig(physics=ENV_PROFILE))
    sim_params: str | None = None

    @property
    def candidate_budget(self) -> CandidateBudget:
        """The objects' candidate budget of ``candidate_pairs``, ``candidate_rounds`` and
        ``candidates_per_pose``."""
        return CandidateBudget(
            self.candidate_pairs, self.candidate_rounds, self.candidates_per_pose
        )

    def calibrated(self) -> EnvConfig:
        """This config with ``sim_params`` applied (itself without): the simulator's physics
        at the fitted values; the believed-pose errors the fitted tag noise; and the
        randomization of friction, mass and grip force centred on the fit, each over its
        fitted 95% interval. A parameter the fit could not identify keeps this config's
        value and range."""
        if self.sim_params is None:
            return self
        from sawyer_grasp_env.calibrate.params import load_sim_params

        fit = load_sim_params(self.sim_params)
        v = fit.values
        return dataclasses.replace(
            self,
            sim=fit.apply(self.sim),
            pose_noise=v.get("pose_noise", self.pose_noise),
            yaw_noise=v.get("yaw_noise", self.yaw_noise),
            friction_range=fit.range("friction") or self.friction_range,
            mass_range=fit.range("object_mass") or self.mass_range,
            grip_force_range=fit.range("grip_force") or self.grip_force_range,
        )

    def __post_init__(self) -> None:
        if self.action_mode not in ("select_residual", "select", "residual"):
            raise InputError(
                f"action_mode must be select_residual, select or residual, got {self.action_mode!r}"
            )
        if self.obs_mode not in ("state", "depth"):
            raise InputError(f"obs_mode must be state or depth, got {self.obs_mode!r}")
        from analytic_planner.ranking import METRICS

        if self.metric not in METRICS:
            raise InputError(f"metric must be one of {', '.join(METRICS)}, got {self.metric!r}")
        if self.pose_cue not in ("none", "camera"):
            raise InputError(f"pose_cue must be none or camera, got {self.pose_cue!r}")
        if len(self.weights) != 3 or not all(0 <= w < float("inf") for w in self.weights):
            raise InputError(f"weights must be 3 finite numbers >= 0, got {self.weights!r}")
        if sum(self.weights) <= 0:
            raise InputError("weights must not all be 0")
        if self.candidates_per_pose < 0:
            raise InputError(f"candidates_per_pose must be >= 0, got {self.candidates_per_pose!r}")
        if self.eager_check_limit < 0:
            raise InputError(f"eager_check_limit must be >= 0, got {self.eager_check_limit!r}")
        for name in (
            "top_k",
            "max_attempts",
            "candidate_pairs",
            "candidate_rounds",
            "depth_size",
            "max_simulators",
            "max_cached_objects",
        ):
            value = getattr(self, name)
            if int(value) != value or value < 1:
                raise InputError(f"{name} must be a positive integer, got {value!r}")
        for name in (
            "friction_range",
            "mass_range",
            "grip_force_range",
            "workspace_x",
            "workspace_y",
        ):
            lo, hi = getattr(self, name)
            if not lo <= hi:
                raise InputError(f"{name} must be (low, high) with low <= high, got {(lo, hi)}")
