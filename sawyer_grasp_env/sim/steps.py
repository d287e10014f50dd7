"""A grasp attempt's steps in PyBullet: the simulator's primitives of the one sequence runner
(:func:`robot_core.runner.run_sequence`), and the simulator's judges after each step (the
object unstable, the arm blocked, a finger missing the object, the lift, the upright placing).

Part of the simulator (:class:`sawyer_grasp_env.sim.execute.GraspSimulator` runs it), so it drives
the simulator's own motions and reads its state.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from robot_core.motion import StepPlan
from robot_core.outcome import AttemptOutcome, Failure
from robot_core.sequence import GraspSequence, Phase, Step
from sawyer_grasp_env.sim.outcome import judge_lift, judge_upright

if TYPE_CHECKING:
    from sawyer_grasp_env.sim.execute import GraspSimulator


class SimSteps:
    """One attempt's steps in PyBullet (:class:`robot_core.runner.StepRobot`).

    The free-space moves are not simulated: the world's reset leaves the arm at the safe pose
    with the fingers open (the ready and open steps), and the pre-grasp step puts the arm at the
    start of the approach (or, with ``skip_free_space``, where the approach first comes near the
    object or the table, moving as the approach moves there). The approach and the lift follow
    the joint paths solved before the attempt; the other moves are solved when they come, from
    the angles the last one reached. With checked ``plans`` (a replay's), every motion follows
    its plan's joint angles and time instead.
    """

    def __init__(
        self,
        sim: GraspSimulator,
        seq: GraspSequence,
        T_grasp: np.ndarray,
        q: np.ndarray,
        planned_width: float | None = None,
        plans: dict[Phase, StepPlan] | None = None,
    ) -> None:
        self.sim, self.seq, self.T_grasp, self.q = sim, seq, T_grasp, q
        self.planned_width, self.plans = planned_width, plans
        self.collided = False
        self.ik_error = 0.0
        self.contact_error = math.nan
        self.contacts: list[list[tuple]] = []  # type: ignore[type-arg]
        self.heights: list[float] = []
        self.touching: list[bool] = []
        self.common: dict[str, object] = {}

    def paths(
        self, approach: np.ndarray, lift: np.ndarray, ik_error: float, lift_error: float
    ) -> None:
        """The approach's and the lift's joint paths and their inverse-kinematics errors."""
        self.approach, self.lift = approach, lift
        self.ik_error, self.lift_error = ik_error, lift_error
        self.duration = self._duration(self.seq.step(Phase.APPROACH))

    def _duration(self, step: Step) -> float:
        """The step's time, s: its checked plan's when following one (the longer of the
        sequence's and the speed limits'), else the sequence's."""
        return step.duration if self.plans is None else self.plans[step.phase].duration

    # ----------------------------------------------------------------- the primitives
    def move(self, step: Step) -> None:
        sim = self.sim
        if step.phase is Phase.READY:
            return  # the world's reset put the arm at the safe pose
        if step.phase is Phase.PREGRASP:
            self._to_approach_start()
        elif step.phase is Phase.APPROACH:
            trace = sim.cfg.record_tip_trace
            self.collided = sim._follow(
                self.approach, self.duration, watch_contact=True, trace=trace
            )
        elif step.phase is Phase.LIFT:
            self.rel0 = np.linalg.inv(sim.tip_pose()) @ sim.object_pose()
            self.q = self.lift[-1]
            sim._follow(self.lift, self._duration(step))
        elif self.plans is not None:
            self.q = self.plans[step.phase].waypoints[-1]
            sim._move(self.q, self._duration(step))
        else:
            self.q, _ = sim.solve_ik(step.T_base_tip, seed=self.q)
            sim._move(self.q, step.duration)

    def gripper(self, step: Step, close: bool) -> None:
        sim = self.sim
        if close:
            sim._close()
            sim._capture("closed")
            self.contacts = sim._finger_contacts()
            self.contact_error = sim._contact_error(self.contacts, self.T_grasp, self.planned_width)
        elif step.phase is not Phase.OPEN:  # the fingers are already open before the grasp
            sim._open_fingers()
            sim._steps(int(step.duration / sim.cfg.time_step))

    def wait(self, step: Step) -> None:
        sim = self.sim
        if step.phase is not Phase.HOLD:
            sim._steps(int(step.duration / sim.cfg.time_step))
            return
        z0 = sim.T_world_obj0[2, 3]
        n_hold = round(step.duration / sim.cfg.time_step)
        for k in range(n_hold):
            if sim.cfg.shake:
                sim._shake_step(self.q, k)
            sim._step()
            if k % 4 == 0 or k == n_hold - 1:
                self.heights.append(float(sim.object_pose()[2, 3] - z0))
                self.touching.append(all(len(c) > 0 for c in sim._finger_contacts()))
        sim._capture("held")

    def judge(self, step: Step) -> AttemptOutcome | None:
        if step.phase is Phase.APPROACH:
            return self._after_approach()
        if step.phase is Phase.CLOSE and any(len(c) == 0 for c in self.contacts):
            return AttemptOutcome(
                False,
                None,
                Failure.MISSED,
                self.collided,
                self.ik_error,
                contact_error=self.contact_error,
            )
        if step.phase is Phase.HOLD:
            return self._after_hold()
        if step.phase is Phase.SETTLE and self.seq.judged_by is Phase.SETTLE:
            upright = self._placed_upright()
            failure = None if upright else Failure.TOPPLED
            return AttemptOutcome(True, upright, failure, **self.common)  # type: ignore[arg-type]
        return None

    # ----------------------------------------------------------------- the judges
    def _to_approach_start(self) -> None:
        sim = self.sim
        approach, velocity = self.approach, None  # the approach starts at rest
        if sim.cfg.physics.skip_free_space:
            skipped = len(approach)
            approach, self.duration = sim._skip_free_space(approach, self.duration)
            if len(approach) < skipped:  # joined mid-way, moving as the approach moves there
                velocity = (approach[1] - approach[0]) * (len(approach) - 1) / self.duration
        self.approach = approach
        sim._reset_arm(approach[0], velocity)
        sim._open_fingers(reset=True)
        sim._capture("pre-grasp")
        sim.tip_trace.clear()

    def _after_approach(self) -> AttemptOutcome | None:
        sim = self.sim
        if sim._unstable():
            return AttemptOutcome(False, None, Failure.UNSTABLE, self.collided, self.ik_error)
        shortfall = float(np.linalg.norm(sim.tip_pose()[:3, 3] - self.T_grasp[:3, 3]))
        if shortfall > sim.cfg.reach_tolerance:  # the arm ran into the table or the object
            return AttemptOutcome(
                False,
                None,
                Failure.BLOCKED,
                self.collided,
                self.ik_error,
                extra={"shortfall": shortfall},
            )
        return None

    def _after_hold(self) -> AttemptOutcome | None:
        sim = self.sim
        ik_error = max(self.ik_error, self.lift_error)
        if sim._unstable():
            return AttemptOutcome(False, None, Failure.UNSTABLE, self.collided, ik_error)
        rel1 = np.linalg.inv(sim.tip_pose()) @ sim.object_pose()
        self.common = dict(
            collided_before_closing=self.collided,
            ik_error=ik_error,
            slip=float(np.linalg.norm(rel1[:3, 3] - self.rel0[:3, 3])),
            min_height=min(self.heights, default=float("nan")),
            grip_forces=sim._grip_forces(),
            contact_error=self.contact_error,
        )
        if not judge_lift(self.heights, self.touching, sim.cfg.lift_threshold):
            return AttemptOutcome(False, None, Failure.DROPPED, **self.common)  # type: ignore[arg-type]
        if self.seq.judged_by is Phase.HOLD:
            return AttemptOutcome(True, None, None, **self.common)  # type: ignore[arg-type]
        return None

    def _placed_upright(self) -> bool:
        sim = self.sim
        sim._capture("placed")
        if sim._unstable():
            return False
        return judge_upright(
            sim.T_world_obj0,
            sim.object_pose(),
            sim.cfg.upright_tolerance,
            sim.cfg.rest_height_tolerance,
        )
