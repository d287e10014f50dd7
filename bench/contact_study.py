"""How the simulator holds a grasp: its contacts at the end of the hold against the contact
model of the handout (and of the planner's metrics).

For planned grasps of the bundled objects (no calibration noise, reference profile), at the end
of the hold each pad's Bullet contact points on the object are read: how many, how far they
spread across the pad, their normal force. From them, the torsional friction the simulator can
give about each pad's normal:

- a pad whose points spread over more than the 5 mm patch resists a twist through their lateral
  friction, up to ``mu sum_i N_i r_i`` (``r_i`` each point's distance from the force centroid
  in the pad plane);
- a pad in point contact gets the torsion law, ``(2/3) mu a N`` (a = 5 mm,
  :mod:`sawyer_grasp_env.sim.torsion`).

Beside it, the handout's soft-finger model, ``gamma N`` with gamma = 0.1 m, and the twist the
grasp must resist: the object's weight about the closing line, ``m g d``. Prints a table and
draws ``docs/contact-study.png`` (each pad's points in the pad plane, sized by force).

Run: ``python bench/contact_study.py [--out docs/contact-study.png]``
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

G = 9.81


def held_contacts(name: str, top: int) -> list[dict[str, Any]]:
    """Each of ``name``'s ``top`` planned grasps attempted once; its pads' contacts at the end
    of the hold."""
    import meshes
    from analytic_planner.config import GraspConfig
    from analytic_planner.gripper import GripperSpec
    from analytic_planner.planner import PlannerConfig, plan_mesh, with_center_of_mass
    from sawyer_grasp_env.sim import GraspSimulator, SimConfig
    from sawyer_grasp_env.sim.torsion import point_contact

    loaded = meshes.load(name)
    gcfg = with_center_of_mass(GraspConfig(), "mesh", loaded.mesh)
    cfg = PlannerConfig(top_k=top, metric="robust_force_closure")
    result, _ = plan_mesh(loaded, seed=0, config=cfg, grasp_config=gcfg, gripper=GripperSpec())
    sim_cfg = SimConfig()
    rows = []

    class Reading(GraspSimulator):
        held: list[list[tuple[Any, ...]]] | None = None

        def _capture(self, label: str) -> None:
            if label == "held":
                self.held = self._finger_contacts()

    with Reading(loaded.mesh, sim_cfg) as sim:
        com_obj = np.asarray(loaded.mesh.center_mass)
        for i, (T_obj_tip, pts) in enumerate(
            zip(result.chosen.T_obj_tip, result.chosen.points, strict=True)
        ):
            sim.held = None
            width = float(np.linalg.norm(pts[1] - pts[0]))
            out = sim.execute(sim.T_world_obj0 @ T_obj_tip, width)
            if sim.held is None or not out.lifted:
                why = out.refused or (out.failure.value if out.failure else "?")
                rows.append({"object": name, "grasp": i, "lifted": False, "why": why})
                continue
            T_obj = sim.object_pose()
            closing = sim.tip_pose()[:3, 1]
            mid = T_obj[:3, :3] @ (0.5 * (pts[0] + pts[1])) + T_obj[:3, 3]
            com = T_obj[:3, :3] @ com_obj + T_obj[:3, 3]
            lever = np.cross(com - mid, np.array([0.0, 0.0, -1.0]))  # weight's moment per N
            demand = abs(float(lever @ closing)) * sim_cfg.object_mass * G
            pads = []
            for contacts in sim.held:
                p = np.array([c[6] for c in contacts])
                n = np.array([c[7] for c in contacts])
                f = np.array([c[9] for c in contacts])
                normal = n.mean(axis=0) / np.linalg.norm(n.mean(axis=0))
                centre = (p * f[:, None]).sum(axis=0) / max(f.sum(), 1e-12)
                d = p - centre
                r = np.linalg.norm(d - np.outer(d @ normal, normal), axis=1)
                point = point_contact(p.tolist(), normal.tolist(), sim_cfg.contact.pad_patch_radius)
                mu = sim_cfg.contact.friction
                bullet = 0.0 if point else mu * float((f * r).sum())
                law = sim_cfg.contact.torsional_friction() * float(f.sum()) if point else 0.0
                pads.append(
                    {
                        "points": len(p),
                        "spread": float(r.max()),
                        "force": float(f.sum()),
                        "point": point,
                        "capacity": bullet + law,
                        "handout": gcfg.gamma * float(f.sum()),
                        "xy": _pad_plane(d, normal),
                        "f": f,
                    }
                )
            rows.append(
                {"object": name, "grasp": i, "lifted": True, "demand": demand, "pads": pads}
            )
    return rows


def _pad_plane(d: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """(n, 2) coordinates of offsets ``d`` in the plane normal to ``normal``, m."""
    a = np.cross(normal, [0.0, 0.0, 1.0])
    if np.linalg.norm(a) < 1e-6:
        a = np.cross(normal, [1.0, 0.0, 0.0])
    a /= np.linalg.norm(a)
    b = np.cross(normal, a)
    return np.stack([d @ a, d @ b], axis=1)


def table(rows: list[dict[str, Any]]) -> str:
    lines = [
        f"{'grasp':<10} {'pad':>3} {'points':>6} {'spread mm':>9} {'N':>6} {'kind':>6} "
        f"{'sim twist N m':>13} {'handout N m':>11} {'weight twist N m':>16}"
    ]
    for row in rows:
        if not row["lifted"]:
            lines.append(f"{row['object']} {row['grasp']:<4} not lifted ({row['why']})")
            continue
        for k, pad in enumerate(row["pads"]):
            kind = "point" if pad["point"] else "spread"
            lines.append(
                f"{row['object'] + ' ' + str(row['grasp']):<10} {k:>3} {pad['points']:>6} "
                f"{1e3 * pad['spread']:9.1f} {pad['force']:6.1f} {kind:>6} "
                f"{pad['capacity']:13.4f} {pad['handout']:11.3f} {row['demand']:16.4f}"
            )
    return "\n".join(lines)


def draw(rows: list[dict[str, Any]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    held = [r for r in rows if r["lifted"]]
    fig, axes = plt.subplots(2, len(held), figsize=(2.4 * len(held), 5.0), squeeze=False)
    for j, row in enumerate(held):
        for k, pad in enumerate(row["pads"]):
            ax = axes[k, j]
            xy = 1e3 * pad["xy"]
            ax.scatter(xy[:, 0], xy[:, 1], s=8 + 6 * pad["f"], color="tab:blue", alpha=0.7)
            ax.add_patch(plt.Circle((0, 0), 5.0, fill=False, ls="--", color="0.5"))
            ax.set(xlim=(-20, 20), ylim=(-20, 20), aspect="equal")
            ax.set_title(
                f"{row['object']} {row['grasp']}, pad {k}\n{pad['points']} pts, "
                f"{pad['force']:.0f} N",
                fontsize=8,
            )
            ax.tick_params(labelsize=7)
    fig.suptitle(
        "simulated pad contacts at the end of the hold (mm, pad plane; dashed: the 5 mm patch)",
        fontsize=9,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--out", default="docs/contact-study.png")
    p.add_argument("--top", type=int, default=3)
    args = p.parse_args()
    rows = [r for name in ("pawn", "nozzle", "cube") for r in held_contacts(name, args.top)]
    print(table(rows))
    draw(rows, Path(args.out))
    caps = [pad["capacity"] for r in rows if r["lifted"] for pad in r["pads"]]
    hand = [pad["handout"] for r in rows if r["lifted"] for pad in r["pads"]]
    print(
        f"median twist capacity per pad: simulator {np.median(caps):.4f} N m, handout "
        f"{np.median(hand):.3f} N m ({np.median(hand) / max(np.median(caps), 1e-12):.0f}x)"
    )
    print(f"wrote {args.out}")
    assert math.isfinite(float(np.median(caps)))


if __name__ == "__main__":
    main()
