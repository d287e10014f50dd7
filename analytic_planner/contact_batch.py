"""One batch of grasps with its contact model built once, for every metric.

Every metric of the handout starts from the same model of a grasp (section 1): the contact
frames, the grasp map ``G`` and, for the two Ferrari-Canny forms, whether the grasp is in force
closure. Scored one metric at a time, a batch rebuilt that model for each: force closure three
times, ``G`` and its SVD twice. A :class:`ContactBatch` builds each piece the first time a metric
asks for it and hands the same arrays to the next. The pieces are made by the same operations as
the one-metric functions, so the scores are identical, bit for bit (tested).
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from analytic_planner._linalg import RangeSplit, split_range
from analytic_planner._types import BoolArray, FloatArray
from analytic_planner.closure import interior_internal_force, positive_internal_force
from analytic_planner.config import GraspConfig
from analytic_planner.contacts import as_grasps, contact_frames, grasp_map

#: A grasp map's key: its torque reference (object frame, metres) and torque scale (1/m).
MapKey = tuple[tuple[float, float, float], float]


class ContactBatch:
    """Validated contacts of n grasps, with frames, grasp maps and force closure cached.

    Parameters
    ----------
    points, normals : (k, 3) or (n, k, 3) array_like
        Contacts (metres) and outward normals, object frame (validated by
        :func:`analytic_planner.contacts.as_grasps`).
    config : GraspConfig, optional
        The contact model: friction, torsion, facets, torque reference and scale.

    Attributes
    ----------
    points, normals : (n, k, 3) float
        The validated contacts and unit outward normals.
    batched : bool
        Whether a batch was passed (False for one (k, 3) grasp).
    config : GraspConfig

    Examples
    --------
    >>> batch = ContactBatch([[0, -0.02, 0], [0, 0.02, 0]], [[0, -1, 0], [0, 1, 0]])
    >>> batch.force_closure.tolist(), batch.grasp_map().shape
    ([True], (1, 6, 8))
    >>> batch.grasp_map() is batch.grasp_map()  # built once
    True
    """

    def __init__(self, points: object, normals: object, config: GraspConfig | None = None):
        g = as_grasps(points, normals)
        self.points: FloatArray = g.points
        self.normals: FloatArray = g.normals
        self.batched: bool = g.batched
        self.config = config or GraspConfig()
        self._maps: dict[MapKey, FloatArray] = {}
        self._splits: dict[MapKey, RangeSplit] = {}

    def __len__(self) -> int:
        return int(self.points.shape[0])

    @property
    def contacts(self) -> int:
        """k, the contacts per grasp."""
        return int(self.points.shape[1])

    @cached_property
    def frames(self) -> FloatArray:
        """(n, k, 3, 3) float: contact frames (:func:`analytic_planner.contacts.contact_frames`)."""
        return contact_frames(self.points, self.normals)

    def grasp_map(
        self, torque_reference: tuple[float, float, float] | None = None, torque_scale: float = 1.0
    ) -> FloatArray:
        """(n, 6, 4k) float: ``G`` with torques about ``torque_reference`` (default: the
        config's), scaled by ``torque_scale``; built once per reference and scale."""
        key = self._key(torque_reference, torque_scale)
        if key not in self._maps:
            self._maps[key] = grasp_map(
                self.points, self.normals, key[0], key[1], frames=self.frames
            )
        return self._maps[key]

    def split(
        self, torque_reference: tuple[float, float, float] | None = None, torque_scale: float = 1.0
    ) -> RangeSplit:
        """The SVD and numerical rank of :meth:`grasp_map` (``_linalg.split_range``), once."""
        key = self._key(torque_reference, torque_scale)
        if key not in self._splits:
            self._splits[key] = split_range(self.grasp_map(*key))
        return self._splits[key]

    @cached_property
    def interior(self) -> FloatArray:
        """(n, 4k) float: an internal force strictly inside every discretized cone, NaN rows
        without force closure (the closed form for two contacts, the LP of
        :func:`analytic_planner.closure.positive_internal_force` otherwise)."""
        if self.contacts == 2:
            return interior_internal_force(self.points, self.normals, self.config, self.frames)
        out = np.full((len(self), 4 * self.contacts), np.nan)
        for i, (p, n) in enumerate(zip(self.points, self.normals, strict=True)):
            f0 = positive_internal_force(p, n, self.config)
            if f0 is not None:
                out[i] = f0
        return out

    @cached_property
    def force_closure(self) -> BoolArray:
        """(n,) bool: force closure of each grasp (as :func:`analytic_planner.force_closure`
        with its default method)."""
        return np.asarray(~np.isnan(self.interior[:, 0]))

    def _key(
        self, torque_reference: tuple[float, float, float] | None, torque_scale: float
    ) -> MapKey:
        ref = self.config.torque_reference if torque_reference is None else torque_reference
        return (tuple(float(v) for v in ref), float(torque_scale))  # type: ignore[return-value]
