"""The env's actions: one codec between (candidate slot, residual) and an action of each mode.

The env decodes with it, and the scripted policies, the warm start and the CLI encode with it,
so that the three action modes are written down once:

============================  ============================  ====================================
mode                          space                         meaning
============================  ============================  ====================================
``"select_residual"``         Box(-1, 1, (K + 6,))          argmax of the first K picks the slot;
                                                            the last 6 are the residual
``"select"``                  Discrete(K)                   the slot, no residual
``"residual"``                Box(-1, 1, (6,))              the residual of the top slot (0)
============================  ============================  ====================================

A residual is a tip-frame offset in action units: translation ``r[:3]`` times the env's
``residual_translation`` (m), rotation vector ``r[3:]`` times ``residual_rotation`` (rad).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces

from sawyer_grasp_common.errors import InputError

#: Numbers of a residual: 3 of translation, 3 of rotation.
RESIDUAL = 6


@dataclass(frozen=True)
class ActionCodec:
    """Actions of ``mode`` over ``top_k`` offered slots.

    Attributes
    ----------
    mode : {"select_residual", "select", "residual"}
    top_k : int
    """

    mode: str
    top_k: int

    def space(self) -> spaces.Space[Any]:
        """The action space."""
        if self.mode == "select":
            return spaces.Discrete(self.top_k)
        size = RESIDUAL if self.mode == "residual" else self.top_k + RESIDUAL
        return spaces.Box(-1.0, 1.0, (size,), np.float32)

    def encode(self, k: int, residual: np.ndarray | None = None) -> Any:
        """The action choosing slot ``k`` with ``residual`` ((6,), action units; none by
        default).

        Raises
        ------
        InputError
            A residual in the ``select`` mode, or a slot other than 0 in the ``residual`` mode.
        """
        r = np.zeros(RESIDUAL, np.float32) if residual is None else np.asarray(residual, np.float32)
        if self.mode == "select":
            if residual is not None:
                raise InputError("the select action mode has no residual")
            return k
        if self.mode == "residual":
            if k != 0:
                raise InputError("the residual action mode always takes the top candidate")
            return r
        action = np.zeros(self.top_k + RESIDUAL, dtype=np.float32)
        action[k] = 1.0
        action[self.top_k :] = r
        return action

    def decode(self, action: Any) -> tuple[int, np.ndarray]:
        """(slot, residual (6,) float) of an action.

        Raises
        ------
        InputError
            The action is not one of the space: a wrong shape or type, NaN, or beyond [-1, 1].
        """
        k = self.top_k
        if self.mode == "select":
            a = np.asarray(action)
            if (
                a.shape not in ((), (1,))
                or not np.issubdtype(a.dtype, np.integer)
                or not 0 <= int(a) < k
            ):
                raise InputError(f"action must be an integer in [0, {k}), got {action!r}")
            return int(a), np.zeros(RESIDUAL)
        a = np.asarray(action, dtype=np.float64)
        expected = (RESIDUAL,) if self.mode == "residual" else (k + RESIDUAL,)
        if a.shape != expected:
            raise InputError(f"action must have shape {expected}, got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise InputError("action must be finite, got NaN or inf")
        if np.any(np.abs(a) > 1.0 + 1e-6):
            raise InputError(
                f"action entries must lie in [-1, 1], got min {a.min():.3g}, max {a.max():.3g}"
            )
        if self.mode == "residual":
            return 0, a
        return int(np.argmax(a[:k])), a[k:]
