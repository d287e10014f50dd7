"""The env's object set: which objects, which of them can be grasped, and their caches.

An episode draws one object of the set (:attr:`EnvConfig.objects`); its mesh, its grasp
candidates (:mod:`sawyer_grasp_env.candidates`, cached on disk) and its simulator are kept in
least-recently-used caches of ``max_cached_objects`` and ``max_simulators``, so a large set
neither recomputes nor keeps a PyBullet client per object. An object the gripper cannot grasp at
all (too large or small, no collision-free approach, an unreadable file) is left out once, with
its reason.
"""

from __future__ import annotations

import os
import sys
import warnings
from typing import Any

import numpy as np

from sawyer_grasp_common.errors import InputError
from sawyer_grasp_env.candidates import (
    ObjectCandidates,
    cached_refusal,
    load_object_mesh,
    object_candidates,
    object_files,
)
from sawyer_grasp_env.config import EnvConfig


class ObjectSet:
    """The objects of one env, with their meshes, candidates and simulators.

    Parameters
    ----------
    config : EnvConfig
        Reads ``objects``, ``candidate_pairs``, ``skip_unreadable``, the cache sizes, and the
        simulator's settings (``sim``, ``place``, ``obs_mode``, ``pose_cue``).

    Attributes
    ----------
    files : list of Path
        The set's mesh files, in order (an object's index is its place here).
    excluded : dict of int to str
        Objects the gripper cannot grasp at all, by index, with the reason.
    meshes, candidates, sims : dict
        The caches, by index, least recently used first.
    current : int or None
        The current episode's object (never dropped from a cache).
    """

    def __init__(self, config: EnvConfig) -> None:
        self.config = config
        self.files = object_files(config.objects)
        self.excluded: dict[int, str] = {}
        self.meshes: dict[int, Any] = {}
        self.candidates: dict[int, ObjectCandidates] = {}
        self.sims: dict[int, Any] = {}
        self.current: int | None = None
        if len(self.files) <= config.eager_check_limit:
            for idx in range(len(self.files)):
                self.graspable(idx)
            self.require_some_graspable()

    def close(self) -> None:
        """Close every simulator."""
        for sim in self.sims.values():
            sim.close()
        self.sims.clear()

    def draw(self, rng: np.random.Generator) -> int:
        """An object index drawn uniformly from the whole set, drawn again while the object is
        ungraspable: the draws an episode consumes do not depend on which objects earlier
        episodes happened to check, so a seeded reset is the same after any history."""
        while True:
            idx = int(rng.integers(len(self.files)))
            if self.graspable(idx):
                return idx
            self.require_some_graspable()

    def named(self, which: Any) -> int:
        """The object ``reset(options={"object": ...})`` names: an index into the set or a
        file stem, in place of the seeded draw (the pose, calibration and dynamics draws
        follow from the seed as usual)."""
        names = [f.stem for f in self.files]
        if isinstance(which, str) and which in names:
            idx = names.index(which)
        elif isinstance(which, (int, np.integer)) and 0 <= int(which) < len(self.files):
            idx = int(which)
        else:
            raise InputError(
                f"options['object'] must be an index 0..{len(self.files) - 1} or a file stem "
                f"of {self.config.objects!r}, got {which!r}"
            )
        if not self.graspable(idx):
            raise InputError(f"{self.files[idx]} cannot be grasped: {self.excluded[idx]}")
        return idx

    def graspable(self, idx: int) -> bool:
        """Whether the object has any collision-free candidate; the first check computes (or
        loads) its candidates and warns once, naming it, when it has none."""
        if idx in self.excluded:
            return False
        if idx in self.candidates:
            self.candidates[idx] = self.candidates.pop(idx)  # most recently used last
            self.meshes[idx] = self.meshes.pop(idx)
            return True
        try:
            mesh = load_object_mesh(self.files[idx])
        except ValueError as err:  # unreadable
            if not self.config.skip_unreadable:
                raise InputError(
                    f"{err} (an unreadable mesh of the object set: without --stop-on-bad, or "
                    "with EnvConfig(skip_unreadable=True), such files are left out)"
                ) from None
            return self._exclude(idx, err)
        refused = cached_refusal(mesh, self.config.candidate_budget, self.config.sim.gripper)
        if refused is not None:  # refused by an earlier process: no work to announce
            return self._exclude(idx, InputError(refused))
        self._announce_first_use(idx, mesh)
        try:
            self.candidates[idx] = object_candidates(
                mesh, self.config.candidate_budget, self.config.sim.gripper
            )
        except ValueError as err:  # too large or small, no collision-free approach
            return self._exclude(idx, err)
        self.meshes[idx] = mesh
        self._forget(keep=idx)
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
        if not candidates_cached(mesh, self.config.candidate_budget, self.config.sim.gripper):
            work.append("its grasp candidates (1-15 s)")
        if work:
            print(
                f"SawyerGrasp-v0: first use of {self.files[idx].name}: building "
                f"{' and '.join(work)}; cached in {cache_dir()} ('sawyer-grasp candidates "
                "--objects SET --workers N' builds them all ahead, in parallel)",
                file=sys.stderr,
                flush=True,
            )

    def _forget(self, keep: int) -> None:
        """Drop the least recently used objects' meshes and candidates beyond
        ``max_cached_objects`` (never ``keep`` nor the current episode's object); a later draw
        reads them again from the disk cache."""
        for old in list(self.candidates):
            if len(self.candidates) <= self.config.max_cached_objects:
                break
            if old not in (keep, self.current):
                del self.candidates[old], self.meshes[old]

    def _exclude(self, idx: int, err: Exception) -> bool:
        self.excluded[idx] = str(err)
        warnings.warn(f"SawyerGrasp-v0: leaving out {self.files[idx]}: {err}", stacklevel=4)
        return False

    def require_some_graspable(self) -> None:
        if len(self.excluded) == len(self.files):
            reasons = "; ".join(f"{self.files[i].name}: {r}" for i, r in self.excluded.items())
            raise InputError(
                f"no object of {self.config.objects!r} can be grasped by the gripper ({reasons})"
            )

    def simulator(self, idx: int, render_mode: str | None = None) -> Any:
        """The object's simulator; at most ``max_simulators`` are kept (least recently used
        closed first), so a large object set does not keep a PyBullet client per object."""
        if idx in self.sims:
            self.sims[idx] = self.sims.pop(idx)  # most recently used last
        while len(self.sims) >= self.config.max_simulators and idx not in self.sims:
            oldest = next(iter(self.sims))
            self.sims.pop(oldest).close()
        if idx not in self.sims:
            import dataclasses

            from sawyer_grasp_env.sim import GraspSimulator

            if not self.graspable(idx):
                raise InputError(f"{self.files[idx]} cannot be grasped: {self.excluded[idx]}")
            mesh = self.meshes[idx]
            sim_cfg = dataclasses.replace(self.config.sim, place=self.config.place)
            # "human" opens the PyBullet window where there is a display to open it on
            gui = render_mode == "human" and bool(os.environ.get("DISPLAY"))
            cameras = (
                render_mode is not None
                or self.config.obs_mode == "depth"
                or self.config.pose_cue == "camera"
            )
            self.sims[idx] = GraspSimulator(mesh, sim_cfg, gui=gui, visuals=cameras)
        return self.sims[idx]
