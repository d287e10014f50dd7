"""Geometry of the Rethink electric parallel gripper, in the tip frame.

Tip frame (course convention, handout Fig. 3): origin at the midpoint of the two contacts, y the
closing axis, z the approach direction (along the fingers, toward the object). The fingertip pads
end ``pad_tip`` beyond the origin; the fingers, the gripper body, the connector plate and the
wrist lie behind it (negative z).

Dimensions come from Rethink's published robot description (standard narrow fingers, collision
shapes) and the handout's figure; the wrist cylinder is an envelope of Sawyer links l5/l6.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Literal, NamedTuple

import numpy as np

from sawyer_grasp_common.errors import InputError


@dataclass(frozen=True)
class GripperSpec:
    """Rethink electric gripper with standard narrow fingers (metres).

    The finger slot sets the inner-pad gap: the fingers are mounted in one of four slots 9.5 mm
    apart and each travels ``finger_stroke``, so slot 3 closes to 3.45 cm and opens to 7.62 cm
    (the handout's figure rounds this to 3.0-7.5 cm). The planner's width limits
    (:attr:`min_opening`, :attr:`max_opening`) follow from the slot, the simulator's URDF from
    the same fields, so a grasp the planner accepts is one the fingers can close on.

    Attributes
    ----------
    slot : int
        Finger slot, 2-4.
    finger_stroke : float
        Travel of each finger from closed to open (URDF joint limit 0.020833 m).
    slot_pitch : float
        Gap change per slot (each finger moves 4.75 mm).
    slot3_closed_gap : float
        Inner-pad gap of slot 3 with the fingers closed.
    squeeze_margin : float
        The fingers must be able to close at least this much past the contacts to press on
        them, so the narrowest grasp is ``closed_gap + squeeze_margin``.
    approach_clearance : float
        The open pads must clear the contacts by this much in total, so the widest grasp is
        ``open_gap - approach_clearance``.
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

    slot: int = 3
    finger_stroke: float = 0.020833
    slot_pitch: float = 0.0095
    slot3_closed_gap: float = 0.0345
    squeeze_margin: float = 0.001
    approach_clearance: float = 0.002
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
        if self.slot not in (2, 3, 4):
            raise InputError(f"finger slot must be 2, 3 or 4, got {self.slot!r}")
        if not 0 < self.min_opening < self.max_opening:
            raise InputError(
                f"need 0 < min_opening < max_opening, got {self.min_opening}, {self.max_opening}"
            )
        for name in ("body_radius", "body_length", "tip_to_base", "wrist_radius"):
            if not getattr(self, name) > 0:
                raise InputError(f"{name} must be > 0, got {getattr(self, name)}")

    @classmethod
    def from_settings(cls, settings: dict[str, object]) -> GripperSpec:
        """The spec recorded in a plan file's ``gripper`` settings.

        The derived values :meth:`settings` writes beside the fields (the gaps and width limits,
        which follow from the slot) are ignored; lists become tuples.

        Raises
        ------
        InputError
            An unknown key, or a value that is not a finite number (three for the sizes).
        """
        if not isinstance(settings, dict):
            raise InputError(f"gripper settings must be a JSON object, got {settings!r}")
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(settings) - names - set(_DERIVED))
        if unknown:
            raise InputError(
                f"unknown gripper setting(s) {', '.join(map(repr, unknown))}; "
                f"expected some of {', '.join(sorted(names))}"
            )
        kwargs = {k: _setting(k, v) for k, v in settings.items() if k in names}
        return cls(**kwargs)  # type: ignore[arg-type]

    def settings(self) -> dict[str, object]:
        """The fields as plain values, with the derived gaps and width limits (m) beside them for
        a reader of the plan file (:meth:`from_settings` ignores those)."""
        out: dict[str, object] = {
            f.name: list(v) if isinstance(v := getattr(self, f.name), tuple) else v
            for f in fields(self)
        }
        for name in ("closed_gap", "open_gap", "min_opening", "max_opening"):
            out[name] = getattr(self, name)
        return out

    @property
    def closed_gap(self) -> float:
        """Inner-pad gap with the fingers closed, m (slot 2: 1.55 cm, 3: 3.45 cm, 4: 5.35 cm)."""
        return self.slot3_closed_gap + (self.slot - 3) * 2 * self.slot_pitch

    @property
    def open_gap(self) -> float:
        """Inner-pad gap with the fingers open, m (slot 3: 7.62 cm)."""
        return self.closed_gap + 2 * self.finger_stroke

    @property
    def min_opening(self) -> float:
        """Narrowest grasp the fingers can squeeze, m."""
        return self.closed_gap + self.squeeze_margin

    @property
    def max_opening(self) -> float:
        """Widest grasp the open fingers can approach, m."""
        return self.open_gap - self.approach_clearance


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
    o, w = spec.open_gap, width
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


#: Values :meth:`GripperSpec.settings` writes for a reader; derived from the fields.
_DERIVED = ("closed_gap", "open_gap", "min_opening", "max_opening")


def _setting(name: str, value: object) -> object:
    """A plan file's gripper value checked: finite numbers (a list of three for the sizes)."""

    def number(x: object) -> bool:
        return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)

    if isinstance(value, list):
        if len(value) != 3 or not all(number(x) for x in value):
            raise InputError(f"gripper setting {name!r} must be 3 finite numbers, got {value!r}")
        return tuple(float(x) for x in value)
    if not number(value):
        raise InputError(f"gripper setting {name!r} must be a finite number, got {value!r}")
    return value


def padded(parts: list[Part], margin: float) -> list[Part]:
    """``parts`` with the gripper's body, connector plate and wrist (the cylinders behind the
    fingers) grown by ``margin`` (m) on every side: what must keep that distance from the object.

    The fingers and pads are left as they are: their clearance of the object across the closing
    axis is the slot's (``max_opening`` is ``approach_clearance`` short of the open gap), and
    the closing pads end ``closing_clearance`` short of their contacts by design.

    >>> body = padded([_cylinder("body", 0.03, -0.1, 0.0)], 0.005)[0]
    >>> [round(v, 3) for v in body.size]
    [0.035, 0.035, 0.11]
    """
    if margin == 0:
        return parts
    out = []
    for part in parts:
        if part.kind == "cylinder":
            r, _, length = part.size
            part = part._replace(size=(r + margin, r + margin, length + 2 * margin))
        out.append(part)
    return out
