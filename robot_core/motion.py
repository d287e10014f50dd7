"""Joint-space plans of a grasp sequence, checked for safety before anything moves.

Every step of a :class:`robot_core.sequence.GraspSequence` becomes joint waypoints by the pure
inverse kinematics of :mod:`robot_core.robot` (straight-line steps every ``path_step``, seeded from
the waypoint before). Before a motion is allowed, every waypoint must reach its pose, stay
within the joint limits, keep the tip inside the workspace box and the pads and the arm's links
above the table, and consecutive waypoints must not jump. The joint-space line the robot is
streamed along between waypoints (a MOVE's whole motion) is checked too, every
``path_check_step`` rad: the tip in the box, the pads and the links above the table, and, on the
way to the grasp, the open fingers out of the object's bounding box. Durations
follow the joint velocity limits at the (capped) speed ratio. A dry run is exactly this plan,
printed.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from robot_core.robot import (
    LOWER,
    MAX_VELOCITY,
    UPPER,
    arm_lowest,
    arm_lowest_many,
    forward_kinematics,
    forward_kinematics_many,
    solve_ik_many,
)
from robot_core.sequence import GraspSequence, Motion, Step
from sawyer_grasp_common.errors import InputError


@dataclass(frozen=True)
class SafetyConfig:
    """Limits every motion is checked against (robot base frame, metres, radians).

    Attributes
    ----------
    workspace_min, workspace_max : (3,) float
        Box the gripper tip must stay in.
    table_z : float or None
        Height of the table top; None: from each calibration, where the object stands
        (:func:`table_height`), as the replay does.
    table_clearance : float
        The pads' ends must stay this far above the table.
    arm_clearance : float
        The arm's link envelopes (:func:`robot_core.robot.arm_lowest`) must stay this far above
        the table (the forearm of a low, level approach is what hits it first).
    pad_reach : float
        How far the pads reach past the tip frame (the gripper's ``pad_tip``).
    speed_ratio : float
        Fraction of the joint velocity limits motions are timed for (Intera's default 0.3).
    max_speed_ratio : float
        ``speed_ratio`` is refused above this.
    max_joint_step : float
        Largest change of any joint between consecutive waypoints of a straight-line motion.
    path_check_step : float
        The joint-space line between consecutive waypoints is checked at points this far apart
        (largest joint change, rad).
    finger_span : float
        Half the open fingers' span across the tip frame's y axis, m (slot 4 opens to 9.5 cm):
        the points kept out of the object's box on the way to the grasp.
    object_margin : float
        The object's bounding box is grown by this on every side, m.
    position_tolerance, angle_tolerance : float
        Largest tip error of a waypoint's inverse kinematics.
    """

    workspace_min: tuple[float, float, float] = (0.25, -0.6, -0.2)
    workspace_max: tuple[float, float, float] = (1.0, 0.6, 0.6)
    table_z: float | None = None
    table_clearance: float = 0.002
    arm_clearance: float = 0.01
    pad_reach: float = 0.0035
    speed_ratio: float = 0.3
    max_speed_ratio: float = 0.5
    max_joint_step: float = 0.15
    path_check_step: float = 0.02
    finger_span: float = 0.048
    object_margin: float = 0.005
    position_tolerance: float = 0.002
    angle_tolerance: float = math.radians(1.0)

    def __post_init__(self) -> None:
        if not 0 < self.speed_ratio <= self.max_speed_ratio <= 1:
            raise InputError(
                f"speed ratio must be in (0, {self.max_speed_ratio}], got {self.speed_ratio!r}"
            )
        lo, hi = np.asarray(self.workspace_min), np.asarray(self.workspace_max)
        if lo.shape != (3,) or hi.shape != (3,) or not np.all(lo < hi):
            raise InputError("workspace_min must be below workspace_max on every axis")
        if self.table_z is not None and not math.isfinite(self.table_z):
            raise InputError(f"table_z must be a finite height in m, got {self.table_z!r}")
        if not self.path_check_step > 0:
            raise InputError(f"path_check_step must be > 0 rad, got {self.path_check_step!r}")


def table_height(T_base_obj: np.ndarray, table_z_obj: float) -> float:
    """The table top's height in the robot base frame: the plan's table plane (``z =
    table_z_obj`` in the object frame, where the object stands) under the calibrated object.

    >>> T = np.eye(4); T[2, 3] = -0.125
    >>> round(table_height(T, -0.025), 6)
    -0.15
    """
    return float(T_base_obj[2, 3] + T_base_obj[2, 2] * table_z_obj)


@dataclass(frozen=True)
class ObjectBox:
    """The object as the motion checks see it: its calibrated pose and its mesh's bounds.

    Attributes
    ----------
    T_base_obj : (4, 4) float
        The object's pose, robot base frame.
    lower, upper : (3,) float
        The mesh's axis-aligned bounds in the object frame, m.
    """

    T_base_obj: np.ndarray
    lower: tuple[float, float, float]
    upper: tuple[float, float, float]

    def contains(self, points: np.ndarray, margin: float) -> np.ndarray:
        """(n,) bool: which of the base-frame points (n, 3) are inside the box grown by
        ``margin``."""
        R, t = self.T_base_obj[:3, :3], self.T_base_obj[:3, 3]
        local = (np.asarray(points) - t) @ R
        lo = np.asarray(self.lower) - margin
        hi = np.asarray(self.upper) + margin
        return np.asarray(np.all((local >= lo) & (local <= hi), axis=1))


@dataclass(frozen=True)
class StepPlan:
    """One step's joint motion.

    Attributes
    ----------
    step : Step
    waypoints : (m, 7) float
        Joint angles to pass through (m = 1 for a point-to-point move; the pose held for
        gripper and wait steps).
    duration : float
        Time for the motion, s: the longer of the sequence's and the speed limit's.
    """

    step: Step
    waypoints: np.ndarray
    duration: float


class UnsafeMotion(InputError):
    """A motion that breaks a :class:`SafetyConfig` limit: nothing is sent to the robot.

    Attributes
    ----------
    kind : str
        Which limit: a key of :data:`LIMITS`.
    """

    def __init__(self, message: str, kind: str) -> None:
        if kind not in LIMITS:
            raise ValueError(f"kind must be one of {', '.join(LIMITS)}, got {kind!r}")
        super().__init__(message)
        self.kind = kind


#: The limits a motion is refused for, and whether the arm could not get there ("unreachable":
#: out of reach, a joint at its limit, out of the workspace box, a jump through a singularity)
#: or would hit something on the way ("blocked": the pads or the arm's links at the table, the
#: open fingers through the object).
LIMITS = {
    "reach": "unreachable",
    "joint limit": "unreachable",
    "workspace": "unreachable",
    "jump": "unreachable",
    "pads at table": "blocked",
    "arm at table": "blocked",
    "object": "blocked",
}


def plan_motion(
    sequence: GraspSequence,
    q_start: np.ndarray,
    safety: SafetyConfig | None = None,
    path_step: float = 0.01,
    obj: ObjectBox | None = None,
) -> list[StepPlan]:
    """Joint waypoints of every step, all checked.

    Parameters
    ----------
    sequence : GraspSequence
        Poses in the robot base frame.
    q_start : (7,) float
        The arm's joint angles now, rad.
    path_step : float
        Waypoint spacing of straight-line steps, m.
    obj : ObjectBox, optional
        The object: the joint-space moves before the gripper closes must not sweep the open
        fingers through its box (a move that ends inside it, as into a bowl, is not refused
        for getting there).

    Raises
    ------
    UnsafeMotion
        Naming the phase and the limit broken.
    """
    [out] = plan_motions([sequence], q_start, safety, path_step, obj)
    if isinstance(out, UnsafeMotion):
        raise out
    return out


def plan_motions(
    sequences: list[GraspSequence],
    q_start: np.ndarray,
    safety: SafetyConfig | None = None,
    path_step: float = 0.01,
    obj: ObjectBox | None = None,
) -> list[list[StepPlan] | UnsafeMotion]:
    """:func:`plan_motion` of many sequences from the same arm angles: each one's plan, or the
    :class:`UnsafeMotion` it would raise.

    Sequences of the same shape (the grasp sequences of many candidates) are planned together:
    the k-th waypoint of every one is solved in one batched inverse kinematics
    (:func:`robot_core.robot.solve_ik_many`) and checked in one pass, at about the cost of one.
    Each sequence meets its checks in the same order as alone, so the answer, and the first
    limit named, are the same as :func:`plan_motion`'s.
    """
    cfg = safety or SafetyConfig()
    if cfg.table_z is None:
        raise InputError("plan_motion needs the table height: SafetyConfig(table_z=...)")
    q0 = np.asarray(q_start, dtype=np.float64)
    out: list[list[StepPlan] | UnsafeMotion] = [[] for _ in sequences]
    groups: dict[tuple[tuple[Motion, bool], ...], list[int]] = {}
    for i, seq in enumerate(sequences):
        shape = tuple((s.motion, s.q_goal is not None) for s in seq.steps)
        groups.setdefault(shape, []).append(i)
    for rows in groups.values():
        batch = _Batch([sequences[i] for i in rows], q0, cfg, cfg.table_z, obj)
        for i, answer in zip(rows, batch.plan(path_step), strict=True):
            out[i] = answer
    return out


class _Batch:
    """Sequences of one shape planned step by step together; a row that breaks a limit keeps
    its :class:`UnsafeMotion` and drops out."""

    def __init__(
        self,
        sequences: list[GraspSequence],
        q0: np.ndarray,
        cfg: SafetyConfig,
        table: float,
        obj: ObjectBox | None,
    ) -> None:
        self.sequences, self.cfg, self.table, self.obj = sequences, cfg, table, obj
        self.q = np.repeat(q0[None], len(sequences), axis=0)  # each row's angles now
        T0 = forward_kinematics(q0, "right_gripper_tip")
        self.T_prev = [T0] * len(sequences)
        self.plans: list[list[StepPlan]] = [[] for _ in sequences]
        self.failed: list[UnsafeMotion | None] = [None] * len(sequences)

    def alive(self, rows: list[int] | range) -> list[int]:
        return [r for r in rows if self.failed[r] is None]

    def plan(self, path_step: float) -> list[list[StepPlan] | UnsafeMotion]:
        closed = False
        for j, first in enumerate(self.sequences[0].steps):
            rows = self.alive(range(len(self.sequences)))
            if not rows:
                break
            steps = {r: self.sequences[r].steps[j] for r in rows}
            paths = self._waypoints(rows, steps, path_step)
            closed = closed or first.motion is Motion.CLOSE
            self._check_paths(steps, paths, sweep=first.motion is Motion.MOVE and not closed)
            for r in self.alive(rows):
                step, path = steps[r], paths[r]
                self.plans[r].append(
                    StepPlan(step, path, _duration(path, self.q[r], step, self.cfg))
                )
                self.q[r], self.T_prev[r] = path[-1], step.T_base_tip
        return [f if f is not None else p for f, p in zip(self.failed, self.plans, strict=True)]

    def _waypoints(
        self, rows: list[int], steps: dict[int, Step], path_step: float
    ) -> dict[int, np.ndarray]:
        """Each row's joint waypoints of its step (the angles now for a step that does not
        move)."""
        cfg, table = self.cfg, self.table
        found: dict[int, list[np.ndarray]] = {r: [] for r in rows}
        targets: dict[int, list[np.ndarray]] = {}
        for r in rows:
            step = steps[r]
            if step.q_goal is not None:
                targets[r] = []
                try:
                    found[r].append(_check_joints(np.asarray(step.q_goal, float), step, cfg, table))
                except UnsafeMotion as exc:
                    self.failed[r] = exc
            elif step.motion is Motion.LINE:
                targets[r] = _line(self.T_prev[r], step.T_base_tip, path_step)
            elif step.motion is Motion.MOVE:
                targets[r] = [step.T_base_tip]
            else:
                targets[r] = []
        for k in range(max(len(t) for t in targets.values())):
            now = [r for r in self.alive(rows) if k < len(targets[r])]
            if not now:
                break
            seeds = np.array([found[r][-1] if found[r] else self.q[r] for r in now])
            T = np.array([targets[r][k] for r in now])
            Q, errors = _reach_many(T, seeds, [steps[r] for r in now], cfg, table)
            for r, q, err in zip(now, Q, errors, strict=True):
                if err is None:
                    found[r].append(q)
                else:
                    self.failed[r] = err
        return {r: np.array(found[r]) if found[r] else self.q[r][None] for r in self.alive(rows)}

    def _check_paths(
        self, steps: dict[int, Step], paths: dict[int, np.ndarray], sweep: bool
    ) -> None:
        """The checks of each row's whole step: no jumps along a line, the joint-space line
        streamed through the waypoints, the open fingers' sweep on the way to the grasp."""
        cfg = self.cfg
        for r, path in paths.items():
            try:
                if steps[r].motion is Motion.LINE:
                    _check_jumps(path, steps[r], cfg)
            except UnsafeMotion as exc:
                self.failed[r] = exc
        rows = self.alive(list(paths))
        lines = [np.vstack([self.q[r], paths[r]]) for r in rows]
        for r, err in zip(
            rows, _between_many(lines, [steps[r] for r in rows], cfg, self.table), strict=True
        ):
            self.failed[r] = err
        if self.obj is None or not sweep:
            return
        rows = self.alive(list(paths))
        lines = [np.vstack([self.q[r], paths[r]]) for r in rows]
        for r, err in zip(
            rows, _clear_of_many(self.obj, lines, [steps[r] for r in rows], cfg), strict=True
        ):
            self.failed[r] = err


def _line(T0: np.ndarray, T1: np.ndarray, path_step: float) -> list[np.ndarray]:
    """Poses along the straight line from ``T0`` to ``T1`` (orientation of ``T1``)."""
    length = float(np.linalg.norm(T1[:3, 3] - T0[:3, 3]))
    n = max(1, math.ceil(length / path_step))
    out = []
    for k in range(1, n + 1):
        T = T1.copy()
        T[:3, 3] = T0[:3, 3] + (T1[:3, 3] - T0[:3, 3]) * k / n
        out.append(T)
    return out


def _reach(
    T: np.ndarray, seed: np.ndarray, step: Step, cfg: SafetyConfig, table: float
) -> np.ndarray:
    """The checked joint angles reaching ``T`` from ``seed`` (:func:`_reach_many` of one)."""
    Q, [err] = _reach_many(T[None], seed[None], [step], cfg, table)
    if err is not None:
        raise err
    return np.asarray(Q[0])


def _reach_many(
    T: np.ndarray, seeds: np.ndarray, steps: list[Step], cfg: SafetyConfig, table: float
) -> tuple[np.ndarray, list[UnsafeMotion | None]]:
    """Joint angles (n, 7) reaching the tip poses ``T`` (n, 4, 4) from ``seeds`` (n, 7), and
    per row the limit it breaks, checked in order: the tip in the workspace box and the pads
    above the table, the inverse kinematics within its tolerances, no joint at its limit, the
    arm's links above the table."""
    errors: list[UnsafeMotion | None] = [None] * len(T)

    def where(i: int | np.integer) -> str:  # only for the message of a refusal
        return f"{steps[i].phase.value}: tip at {np.round(T[i, :3, 3], 3).tolist()} m"

    for i in np.flatnonzero(np.any(_tip_flags(T, cfg, table), axis=0)):
        errors[i] = _caught(_check_tip, T[i], where(i), cfg, table)
    Q = seeds.astype(np.float64, copy=True)
    ok = np.array([e is None for e in errors])
    if ok.any():
        sol = solve_ik_many(T[ok], seeds[ok])
        Q[ok] = sol.q
        for i, pos, ang in zip(
            np.flatnonzero(ok), sol.position_error, sol.angle_error, strict=True
        ):
            if pos > cfg.position_tolerance or ang > cfg.angle_tolerance:
                errors[i] = UnsafeMotion(
                    f"{where(i)} is out of reach (inverse kinematics misses by "
                    f"{pos * 1000:.1f} mm, {math.degrees(ang):.1f} deg)",
                    "reach",
                )
    at_limit = _at_limits(Q)
    low = arm_lowest_many(Q) < table + cfg.arm_clearance
    for i in np.flatnonzero(at_limit | low):
        if errors[i] is None:
            errors[i] = _caught(_check_limits, Q[i], where(i)) or _caught(
                _check_arm, Q[i], where(i), cfg, table
            )
    return Q, errors


def _caught(check: Callable[..., object], *args: object) -> UnsafeMotion | None:
    """The :class:`UnsafeMotion` ``check(*args)`` raises, or None."""
    try:
        check(*args)
    except UnsafeMotion as exc:
        return exc
    return None


def _check_joints(q: np.ndarray, step: Step, cfg: SafetyConfig, table: float) -> np.ndarray:
    """A joint-space goal (the safe pose) inside the joint limits, its tip inside the workspace
    box and above the table, its links above the table."""
    where = f"{step.phase.value}: joint angles {np.round(q, 3).tolist()}"
    _check_limits(q, where)
    _check_tip(forward_kinematics(q, "right_gripper_tip"), where, cfg, table)
    _check_arm(q, where, cfg, table)
    return q


def _between_many(
    paths: list[np.ndarray], steps: list[Step], cfg: SafetyConfig, table: float
) -> list[UnsafeMotion | None]:
    """The joint-space line through each path (m, 7), as the robot is streamed along it,
    checked every ``path_check_step`` rad: tip in the workspace box, pads and links above the
    table. All points of all paths are checked at once; the first one flagged on a path is
    checked again on its own, which names the limit it breaks."""
    points = [
        np.array(list(_on_the_way(p, cfg.path_check_step, ends=False))).reshape(-1, 7)
        for p in paths
    ]
    errors: list[UnsafeMotion | None] = [None] * len(paths)
    Q = np.vstack(points) if points else np.empty((0, 7))
    if not len(Q):
        return errors
    T = forward_kinematics_many(Q, "right_gripper_tip")
    flagged = np.any(_tip_flags(T, cfg, table), axis=0) | (
        arm_lowest_many(Q) < table + cfg.arm_clearance
    )
    ends = np.cumsum([len(p) for p in points])
    for k in np.flatnonzero(flagged):
        i = int(np.searchsorted(ends, k, side="right"))
        if errors[i] is not None:
            continue
        where = f"{steps[i].phase.value}: on the way, tip at {np.round(T[k, :3, 3], 3).tolist()} m"
        dips = " (the joint-space motion dips)"
        errors[i] = _caught(_check_tip, T[k], where, cfg, table, dips) or _caught(
            _check_arm, Q[k], where, cfg, table, dips
        )
    return errors


def _check_between(path: np.ndarray, step: Step, cfg: SafetyConfig, table: float) -> None:
    """:func:`_between_many` of one path, raising."""
    [err] = _between_many([path], [step], cfg, table)
    if err is not None:
        raise err


def _on_the_way(path: np.ndarray, spacing: float, ends: bool) -> Iterator[np.ndarray]:
    """Joint angles along the joint-space line through ``path``, at most ``spacing`` rad apart
    (largest joint change); each segment's end too when ``ends``."""
    for a, b in itertools.pairwise(path):
        n = math.ceil(float(np.abs(b - a).max()) / spacing)
        for k in range(1, n + 1 if ends else n):
            yield a + (b - a) * (k / n)


def _tip_flags(T: np.ndarray, cfg: SafetyConfig, table: float) -> np.ndarray:
    """(2, n) bool of tip poses ``T`` (n, 4, 4): outside the workspace box; the pads (reaching
    along tip z) within ``table_clearance`` of the table."""
    p = T[:, :3, 3]
    outside = np.any((p < cfg.workspace_min) | (p > cfg.workspace_max), axis=1)
    pads = p[:, 2] + cfg.pad_reach * np.minimum(0.0, T[:, 2, 2])
    return np.array([outside, pads < table + cfg.table_clearance])


def _check_tip(T: np.ndarray, where: str, cfg: SafetyConfig, table: float, note: str = "") -> None:
    """The tip inside the workspace box, the pads (reaching along tip z) above the table."""
    outside, low = _tip_flags(np.asarray(T)[None], cfg, table)[:, 0]
    if outside:
        raise UnsafeMotion(
            f"{where} leaves the workspace box {cfg.workspace_min}-{cfg.workspace_max}",
            "workspace",
        )
    if low:
        raise UnsafeMotion(
            f"{where}: the pads would come within {cfg.table_clearance * 1000:.0f} mm of the "
            f"table{note}",
            "pads at table",
        )


def _check_arm(q: np.ndarray, where: str, cfg: SafetyConfig, table: float, note: str = "") -> None:
    """The arm's link envelopes above the table by ``arm_clearance``."""
    if arm_lowest(q) < table + cfg.arm_clearance:
        raise UnsafeMotion(
            f"{where}: the arm's links would come within {cfg.arm_clearance * 1000:.0f} mm of "
            f"the table{note}",
            "arm at table",
        )


def _at_limits(Q: np.ndarray) -> np.ndarray:
    """(n,) bool: which joint angles (n, 7) have a joint at (within 1e-6 rad of) its limit."""
    return np.asarray(np.any((Q <= LOWER + 1e-6) | (Q >= UPPER - 1e-6), axis=1))


def _check_limits(q: np.ndarray, where: str) -> None:
    if _at_limits(np.asarray(q)[None])[0]:
        raise UnsafeMotion(f"{where} needs a joint at its limit", "joint limit")


def _finger_points(Q: np.ndarray, span: float) -> np.ndarray:
    """(n, 3, 3) base-frame points of the open gripper at arm angles ``Q`` (n, 7): the tip,
    then the pads ``span`` to either side of it along the tip frame's -y and +y."""
    T = forward_kinematics_many(Q, "right_gripper_tip")
    tip, y = T[:, None, :3, 3], T[:, None, :3, 1]
    return np.asarray(tip + np.array([0.0, -span, span])[None, :, None] * y)


def _clear_of_many(
    obj: ObjectBox, paths: list[np.ndarray], steps: list[Step], cfg: SafetyConfig
) -> list[UnsafeMotion | None]:
    """The open fingers stay out of the object's box along the joint-space line of each MOVE's
    path (m, 7), unless the move ends inside it; all paths' points checked at once."""
    ends = _finger_points(np.array([p[-1] for p in paths]).reshape(-1, 7), cfg.finger_span)
    into = [bool(obj.contains(e, cfg.object_margin).any()) for e in ends]
    points_of = [
        np.array(list(_on_the_way(p, cfg.path_check_step, ends=True))).reshape(-1, 7) for p in paths
    ]
    errors: list[UnsafeMotion | None] = [None] * len(paths)
    Q = np.vstack(points_of) if points_of else np.empty((0, 7))
    points = _finger_points(Q, cfg.finger_span)
    inside = np.asarray(obj.contains(points.reshape(-1, 3), cfg.object_margin)).reshape(len(Q), 3)
    hit = np.asarray(inside.any(axis=1))
    start = 0
    for i, Qi in enumerate(points_of):
        hits = np.flatnonzero(hit[start : start + len(Qi)])
        if len(hits) and not into[i]:
            where = np.round(points[start + hits[0], 0], 3).tolist()
            errors[i] = UnsafeMotion(
                f"{steps[i].phase.value}: on the way, the open fingers (tip at {where} m) would "
                "sweep through the object",
                "object",
            )
        start += len(Qi)
    return errors


def _check_clear_of(obj: ObjectBox, path: np.ndarray, step: Step, cfg: SafetyConfig) -> None:
    """:func:`_clear_of_many` of one path, raising."""
    [err] = _clear_of_many(obj, [path], [step], cfg)
    if err is not None:
        raise err


def _check_jumps(path: np.ndarray, step: Step, cfg: SafetyConfig) -> None:
    if len(path) < 2:
        return
    jump = float(np.abs(np.diff(path, axis=0)).max())
    if jump > cfg.max_joint_step:
        raise UnsafeMotion(
            f"{step.phase.value}: a joint jumps {jump:.2f} rad between waypoints "
            f"(limit {cfg.max_joint_step}): the straight line passes near a singularity",
            "jump",
        )


def _duration(path: np.ndarray, q_from: np.ndarray, step: Step, cfg: SafetyConfig) -> float:
    travel = np.abs(np.diff(np.vstack([q_from, path]), axis=0)).sum(axis=0)
    at_speed = float((travel / (cfg.speed_ratio * MAX_VELOCITY)).max())
    return max(step.duration, at_speed)


def describe(plans: list[StepPlan]) -> str:
    """The plan as a table for a person (the dry run's output)."""
    lines = [f"{'phase':<10} {'motion':<6} {'tip x y z (m)':<24} {'waypoints':>9} {'s':>6}"]
    for p in plans:
        xyz = " ".join(f"{v:7.3f}" for v in p.step.T_base_tip[:3, 3])
        lines.append(
            f"{p.step.phase.value:<10} {p.step.motion.value:<6} {xyz:<24} "
            f"{len(p.waypoints):>9} {p.duration:>6.2f}"
        )
    return "\n".join(lines)
