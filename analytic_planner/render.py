"""Pictures of planned grasps (matplotlib, headless): one panel per grasp with its scores."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from analytic_planner._types import FloatArray
from analytic_planner.gripper import GripperSpec
from analytic_planner.plan_file import Plan, PlannedGrasp
from sawyer_grasp_common.errors import InputError

_MAX_FACES = 20000


def render_plan(plan: Plan, mesh: trimesh.Trimesh, path: str | Path, columns: int = 3) -> None:
    """Draw every grasp of ``plan`` on ``mesh`` into one PNG.

    Each panel shows the object, the two contacts with their normals, the closing line, the
    closed fingers and the gripper body along the approach axis, and the pre-grasp point, seen
    from the side of the approach; its title carries the rank and the scores.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(plan.grasps)
    if n == 0:
        raise InputError("plan has no grasps to draw")
    cols = min(columns, n)
    rows = int(np.ceil(n / cols))
    fig = plt.figure(figsize=(4.6 * cols, 4.8 * rows), dpi=110)
    tris, shade = _surface(mesh)
    spec = GripperSpec.from_settings(plan.settings.get("gripper", {}))
    for i, grasp in enumerate(plan.grasps):
        ax = fig.add_subplot(rows, cols, i + 1, projection="3d")
        _draw_grasp(ax, tris, shade, mesh, grasp, spec)
        ax.set_title(_title(i, grasp, plan.metric), fontsize=8.5)
    fig.suptitle(
        f"{plan.object_name}: top {n} grasps by {plan.metric.replace('_', ' ')}", fontsize=12
    )
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        fig.savefig(path, format="png")
    finally:
        plt.close(fig)


def _surface(mesh: trimesh.Trimesh) -> tuple[FloatArray, FloatArray]:
    faces = np.arange(len(mesh.faces))
    if len(faces) > _MAX_FACES:  # keep the biggest faces: the silhouette survives
        faces = np.argsort(-mesh.area_faces)[:_MAX_FACES]
    light = np.array([0.4, -0.5, 0.75])
    light /= np.linalg.norm(light)
    shade = 0.35 + 0.55 * np.clip(mesh.face_normals[faces] @ light, 0, 1)
    return np.asarray(mesh.triangles[faces]), shade


def _title(rank: int, g: PlannedGrasp, metric: str) -> str:
    s = g.scores
    grav = s["gravity_resistance"]
    grav_text = "inf" if grav is None or not np.isfinite(grav) else f"{grav:.2f} N"
    return (
        f"#{rank}  width {g.width * 100:.1f} cm  FC {'yes' if s['force_closure'] else 'no'}\n"
        f"gravity {grav_text}  eps {s['ferrari_canny']:.4f}  MC {s['ferrari_canny_mc']:.4f}\n"
        f"robust FC {s['robust_force_closure']:.2f} ± {s['robust_force_closure_stderr']:.2f}"
    )


def _box_edges(lo: FloatArray, hi: FloatArray) -> list[FloatArray]:
    grid = np.meshgrid(*[(lo[k], hi[k]) for k in range(3)], indexing="ij")
    corners = np.stack([g.ravel() for g in grid], axis=1)
    edges = []
    for a in range(8):
        for b in range(a + 1, 8):
            if np.sum(corners[a] != corners[b]) == 1:
                edges.append(np.stack([corners[a], corners[b]]))
    return edges


def _gripper_lines(g: PlannedGrasp, spec: GripperSpec) -> list[FloatArray]:
    """Closed fingers and the body outline, in the tip frame."""
    w = g.width
    px, py, pz = spec.pad_size
    fx, fy, fz = spec.finger_size
    tip = spec.pad_tip
    lines: list[FloatArray] = []
    for sign in (-1.0, 1.0):
        ys = sorted([sign * w / 2, sign * (w / 2 + py)])
        lines += _box_edges(np.array([-px / 2, ys[0], tip - pz]), np.array([px / 2, ys[1], tip]))
        ys = sorted([sign * (w / 2 + py), sign * (w / 2 + py + fy)])
        lines += _box_edges(np.array([-fx / 2, ys[0], tip - fz]), np.array([fx / 2, ys[1], tip]))
    r = spec.body_radius
    front, back = -(spec.tip_to_base - spec.body_length), -spec.tip_to_base
    span = max(w / 2 + py + fy, r)
    lines.append(np.array([[0, -span, tip - fz], [0, span, tip - fz]]))
    lines += _box_edges(np.array([-r, -r, back]), np.array([r, r, front]))
    return lines


def panel_limits(bounds: FloatArray, points: FloatArray) -> tuple[FloatArray, float]:
    """The cube a panel shows: centred on the object and the drawn gripper together, with a
    half-side 5% larger than half their largest extent (so neither is cut off, and the
    object is not pushed into a corner by empty space).

    Parameters
    ----------
    bounds : (2, 3) float
        The mesh's bounds, m.
    points : (m, 3) float
        Every drawn gripper point, m.

    Returns
    -------
    centre : (3,) float
    radius : float
        Half the side of the cube, m.
    """
    both = np.vstack([bounds, points])
    lo, hi = both.min(axis=0), both.max(axis=0)
    return (lo + hi) / 2, 0.525 * float(np.max(hi - lo))


def _draw_grasp(
    ax: object,
    tris: FloatArray,
    shade: FloatArray,
    mesh: trimesh.Trimesh,
    g: PlannedGrasp,
    spec: GripperSpec,
) -> None:
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    colors = np.stack([shade * 0.75, shade * 0.8, shade * 0.9, np.full_like(shade, 0.55)], 1)
    ax.add_collection3d(Poly3DCollection(tris, facecolors=colors, edgecolor="none"))  # type: ignore[attr-defined]
    R, t = g.T_obj_tip[:3, :3], g.T_obj_tip[:3, 3]
    world = [seg @ R.T + t for seg in _gripper_lines(g, spec)]
    ax.add_collection3d(Line3DCollection(world, colors="tab:blue", linewidths=1.0))  # type: ignore[attr-defined]
    c = g.contacts
    ax.plot(c[:, 0], c[:, 1], c[:, 2], color="tab:red", lw=1.6)  # type: ignore[attr-defined]
    ax.scatter(c[:, 0], c[:, 1], c[:, 2], color="tab:red", s=28, depthshade=False)  # type: ignore[attr-defined]
    arrow = 0.02 * g.normals
    ax.quiver(c[:, 0], c[:, 1], c[:, 2], arrow[:, 0], arrow[:, 1], arrow[:, 2], color="darkred")  # type: ignore[attr-defined]
    pre = g.T_obj_pregrasp[:3, 3]
    ax.plot(*np.stack([pre, t]).T, color="tab:green", ls="--", lw=1.2)  # type: ignore[attr-defined]
    centre, radius = panel_limits(np.asarray(mesh.bounds), np.concatenate(world))
    for setter, k in ((ax.set_xlim, 0), (ax.set_ylim, 1), (ax.set_zlim, 2)):  # type: ignore[attr-defined]
        setter(centre[k] - radius, centre[k] + radius)
    ax.set_box_aspect((1, 1, 1))  # type: ignore[attr-defined]
    # a three-quarter view from the side of the tip's x axis: the jaws open left-right and the
    # grasp's position along the object stays visible
    view = -R[:, 0]
    elev = float(np.degrees(np.arcsin(np.clip(view[2], -1, 1))))
    azim = float(np.degrees(np.arctan2(view[1], view[0])))
    ax.view_init(elev=float(np.clip(elev, -30, 45)) + 20, azim=azim + 35)  # type: ignore[attr-defined]
    ax.set_axis_off()  # type: ignore[attr-defined]
