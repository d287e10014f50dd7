"""Length units of mesh files, and a check that a mesh has the size of a graspable object.

Mesh files carry no units. Course meshes are in metres; CAD exports are often in millimetres and
pybullet_data's models in arbitrary units (its duck is 1.65 m long). A mesh outside
:data:`GRASPABLE_EXTENT` is almost always in the wrong unit, so :func:`check_size` names the
unit that would give it a plausible size.
"""

from __future__ import annotations

from sawyer_grasp_common.errors import InputError

#: Metres per unit of each accepted ``--units`` value.
UNITS: dict[str, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254}
_UNIT_NAMES = {"m": "metres", "cm": "centimetres", "mm": "millimetres", "in": "inches"}

#: Smallest and largest extent (m) of an object the gripper could be meant for: 1 to 50 cm.
GRASPABLE_EXTENT = (0.01, 0.5)


def check_size(extent: float, scale: float = 1.0, name: str = "the mesh") -> None:
    """Refuse a mesh whose largest extent is not 1-50 cm, naming a unit that would fit.

    Parameters
    ----------
    extent : float
        Largest bounding-box extent after scaling, m.
    scale : float
        The factor already applied (file units to metres).
    name : str
        What to call the mesh in the message.

    Raises
    ------
    InputError
        With the size in file units and the ``--units`` (or ``--scale``) that would fit.

    Examples
    --------
    >>> check_size(0.15)
    >>> check_size(150.0)
    Traceback (most recent call last):
    ...
    sawyer_grasp_common.errors.InputError: the mesh is 150 units across (largest extent), \
150 m as metres: outside the 1-50 cm of a graspable object; if it is in millimetres use \
--units mm (15 cm)
    """
    lo, hi = GRASPABLE_EXTENT
    if lo <= extent <= hi:
        return
    raw = extent / scale
    fits = [u for u, f in UNITS.items() if lo <= raw * f <= hi and u != "m"]
    read_as = f"{_fmt(extent)} m as {'metres' if scale == 1.0 else f'scaled by {scale:g}'}"
    if fits:
        unit = min(fits, key=lambda u: abs(raw * UNITS[u] - 0.1))  # nearest to a 10 cm object
        hint = (
            f"if it is in {_UNIT_NAMES[unit]} use --units {unit} "
            f"({_fmt(100 * raw * UNITS[unit])} cm)"
        )
    else:
        hint = f"give --scale so that it is 1-50 cm (--scale {0.1 / raw:.3g} makes it 10 cm)"
    raise InputError(
        f"{name} is {_fmt(raw)} units across (largest extent), {read_as}: outside the 1-50 cm "
        f"of a graspable object; {hint}"
    )


def _fmt(x: float) -> str:
    return f"{x:.3g}"
