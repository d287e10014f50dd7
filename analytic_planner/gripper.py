"""Geometry of the Rethink electric parallel gripper, in the tip frame.

Tip frame (course convention, handout Fig. 3): origin at the midpoint of the two contacts, y the
closing axis, z the approach direction (along the fingers, toward the object). The fingertip pads
end ``pad_tip`` beyond the origin; the fingers, the gripper body, the connector plate and the
wrist lie behind it (negative z).

Dimensions come from Rethink's published robot description (standard narrow fingers, collision
shapes) and the handout's figure; the wrist cylinder is an envelope of Sawyer links l5/l6.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np


@dataclass(frozen=True)
class GripperSpec:
    """Rethink electric gripper with standard narrow fingers (metres).

    Attributes
    ----------
    min_opening, max_opening : float
        Inner-pad gap range; the handout's 3.0 and 7.5 cm (finger slot 3 gives 3.45-7.62 cm).
    length : float
        Handout's gripper length, palm face to fingertip (10.5 cm); informational.
    pad_size : (3,) float
        Soft pad box (x, y = thickness along the closing axis, z = length along the finger).
    finger_size : (3,) float
        Finger box behind the pad (x, y, z).
    pad_tip : float
        How far the pads reach past the tip-frame origin along z.
    body_radius, body_length : float
        Gripper body cylinder; its front face is ``tip_to_base - body_length`` behind the origin.
    tip_to_base : float
        Distance from the tip frame back to the gripper base (right_gripper_tip, 0.14062 m).
    plate_radius, plate_thickness : float
        Connector plate behind the base.
    wrist_radius, wrist_length : float
        Envelope of the wrist links behind the plate.
    closing_clearance : float
        While the jaws close, the object may come no nearer the pads than this ahead of the
        contact plane (tolerates the curvature of the object under a flat pad).
    """

    min_opening: float = 0.030
    max_opening: float = 0.075
    length: float = 0.105
    pad_size: tuple[float, float, float] = (0.016, 0.007, 0.037)
    finger_size: tuple[float, float, float] = (0.010, 0.0135, 0.075)
    pad_tip: float = 0.0035
    body_radius: float = 0.029
    body_length: float = 0.100
    tip_to_base: float = 0.14062
    plate_radius: float = 0.040
    plate_thickness: float = 0.010
    wrist_radius: float = 0.045
    wrist_length: float = 0.120
    closing_clearance: float = 0.002

    def __post_init__(self) -> None:
        if not 0 < self.min_opening < self.max_opening:
            raise ValueError(
                f"need 0 < min_opening < max_opening, got {self.min_opening}, {self.max_opening}"
            )
        for name in ("body_radius", "body_length", "tip_to_base", "wrist_radius"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")


class Part(NamedTuple):
    """One collision shape of the gripper, in the tip frame.

    Attributes
    ----------
    name : str
    kind : {"box", "cylinder"}
    size : (3,) float
        Box extents (x, y, z), or (radius, radius, length) of a cylinder along z.
    center : (3,) float
        Centre in the tip frame, metres (shapes are axis-aligned in the tip frame).
    """

    name: str
    kind: Literal["box", "cylinder"]
    size: tuple[float, float, float]
    center: tuple[float, float, float]


def _box(name: str, lo: Sequence[float], hi: Sequence[float]) -> Part:
    size = np.asarray(hi) - np.asarray(lo)
    centre = 0.5 * (np.asarray(hi) + np.asarray(lo))
    return Part(name, "box", tuple(map(float, size)), tuple(map(float, centre)))  # type: ignore[arg-type]


def _cylinder(name: str, radius: float, z_lo: float, z_hi: float) -> Part:
    return Part(name, "cylinder", (radius, radius, z_hi - z_lo), (0.0, 0.0, 0.5 * (z_lo + z_hi)))


def collision_parts(spec: GripperSpec, width: float, travel: float) -> list[Part]:
    """The gripper's collision volumes for a grasp of ``width``, approached over ``travel``.

    The fingers approach fully open, so the open finger blocks and everything behind them are
    swept back along -z by ``travel`` (the pre-grasp offset). Closing, each pad sweeps from the
    open position to ``closing_clearance`` short of the contact plane, and the finger behind the
    pad sweeps to the pad's thickness behind it. None of these may touch the object.

    Parameters
    ----------
    width : float
        Distance between the contacts, metres.
    travel : float
        Approach distance from the pre-grasp pose, metres.

    Returns
    -------
    list of Part
    """
    o, w = spec.max_opening, width
    px, py, pz = spec.pad_size
    fx, fy, fz = spec.finger_size
    tip = spec.pad_tip
    bx = max(px, fx) / 2
    parts = []
    for side, sign in (("left", -1.0), ("right", 1.0)):

        def span(a: float, b: float, s: float = sign) -> tuple[float, float]:
            return (min(s * a, s * b), max(s * a, s * b))

        y0, y1 = span(o / 2, o / 2 + py + fy)
        parts.append(
            _box(f"{side} finger (open, approach)", [-bx, y0, tip - fz - travel], [bx, y1, tip])
        )
        y0, y1 = span(w / 2 + spec.closing_clearance, o / 2)
        if y1 > y0:
            parts.append(_box(f"{side} pad (closing)", [-px / 2, y0, tip - pz], [px / 2, y1, tip]))
        y0, y1 = span(w / 2 + py, o / 2)
        if y1 > y0:
            parts.append(
                _box(f"{side} finger (closing)", [-fx / 2, y0, tip - fz], [fx / 2, y1, tip - pz])
            )
    body_front = -(spec.tip_to_base - spec.body_length)
    base = -spec.tip_to_base
    plate_back = base - spec.plate_thickness
    parts.append(_cylinder("gripper body", spec.body_radius, base - travel, body_front))
    parts.append(_cylinder("connector plate", spec.plate_radius, plate_back - travel, base))
    wrist_back = plate_back - spec.wrist_length
    parts.append(_cylinder("wrist", spec.wrist_radius, wrist_back - travel, plate_back))
    return parts
