"""The result of one simulated grasp attempt."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class AttemptOutcome:
    """Result of one simulated grasp attempt.

    Attributes
    ----------
    lifted : bool
        The object stayed ``lift_threshold`` above its start for the whole hold, touching both
        fingers.
    placed_upright : bool or None
        After transport and release it rests on the table within ``upright_tolerance`` of its
        start orientation (None when the place phase is off or never reached).
    failure : str or None
        First thing that went wrong: ``"unreachable"``, ``"missed"`` (the fingers closed on
        nothing), ``"dropped"``, ``"toppled"``, ``"unstable"`` (physics blew up).
    collided_before_closing : bool
        The open gripper touched the object during the approach.
    ik_error : float
        Largest tip position error of the inverse kinematics used, m.
    slip : float
        Object displacement relative to the tip from the start of the lift to the end of the
        hold, m (nan when not lifted that far).
    min_height : float
        Lowest object height above its start during the hold, m.
    grip_forces : tuple of float
        Normal force on the object from each finger at the end of the hold, N.
    contact_error : float
        Mean distance of the simulated finger contacts from the planned contacts, m (nan without
        contact).
    """

    lifted: bool
    placed_upright: bool | None
    failure: str | None
    collided_before_closing: bool = False
    ik_error: float = float("nan")
    slip: float = float("nan")
    min_height: float = float("nan")
    grip_forces: tuple[float, float] = (float("nan"), float("nan"))
    contact_error: float = float("nan")
    extra: dict[str, float] = field(default_factory=dict)
