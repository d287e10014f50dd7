"""``sawyer-grasp perceive``: an object's size and pose from the simulated depth camera."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from analytic_planner.cli_args import nonnegative_int


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``perceive`` to the ``sawyer-grasp`` parser."""
    p = sub.add_parser(
        "perceive",
        help="estimate an object's size and pose from the simulated RGB-D camera (no AR tag)",
        description=(
            "Put a bundled object at a seeded random pose on the simulated table, take a depth "
            "image with a RealSense D435-like camera (640x480, its depth noise and missing "
            "pixels unless --no-noise), and estimate from the image alone: the table plane "
            "(RANSAC), the object's points, and its size and pose (a box fit for the cube; ICP "
            "of the known mesh over its resting poses for the pawn and the nozzle). Prints the "
            "estimate, the truth and the errors; --out writes the record that 'sawyer-grasp "
            "plan --from-camera' plans on."
        ),
    )
    p.add_argument("--scene", choices=("cube", "pawn", "nozzle"), required=True)
    p.add_argument("--seed", type=nonnegative_int, default=0, help="scene seed (0)")
    p.add_argument("--camera", choices=("wrist", "head"), default="wrist", help="mount (wrist)")
    p.add_argument("--no-noise", action="store_true", help="a perfect depth image")
    p.add_argument("--json", action="store_true", help="print the record as JSON")
    p.add_argument("--png", help="draw the point cloud with the fitted box")
    p.add_argument("--out", help="write the record (JSON) for plan --from-camera")
    p.set_defaults(func=_cmd_perceive)


def _cmd_perceive(args: argparse.Namespace) -> int:
    import dataclasses

    from analytic_planner.outputs import atomic_outputs, check_writable
    from sawyer_grasp_common.errors import InputError
    from sawyer_grasp_env.perceive import perceive_scene
    from sawyer_grasp_env.sim.camera import CameraConfig
    from sawyer_grasp_env.sim.process import c_stdout_to_stderr

    c_stdout_to_stderr()
    if args.png and not args.png.lower().endswith(".png"):
        raise InputError(f"--png must name a .png file, got {args.png!r}")
    check_writable({"--png": args.png, "--out": args.out})
    camera = dataclasses.replace(CameraConfig(), mount=args.camera, noise=not args.no_noise)
    result = perceive_scene(args.scene, args.seed, camera)
    record = {**result.to_json(), "camera": {"mount": args.camera, "noise": camera.noise}}
    with atomic_outputs() as out:
        if args.out:
            out.write_text(args.out, json.dumps(record, indent=2) + "\n")
        if args.png:
            from sawyer_grasp_env.perceive_plot import perception_png

            perception_png(result, out.path(args.png))
    if args.json:
        print(json.dumps(record, indent=2))
    else:
        print(_table(record))
    for note in result.notes:
        print(f"note: {note}", file=sys.stderr)
    written = [str(p) for p in (args.out, args.png) if p]
    if written:
        print(f"wrote {' and '.join(written)}", file=sys.stderr)
    return 0


def _table(record: dict[str, Any]) -> str:
    est, truth, err = record["estimate"], record["truth"], record["errors"]

    def mm(v: list[float]) -> str:
        return " x ".join(f"{1000 * x:.1f}" for x in v)

    return "\n".join(
        [
            f"{record['scene']} (seed {record['seed']}):   estimate                  truth",
            f"size (mm)            {mm(est['size_m']):<26}{mm(truth['size_m'])}",
            f"position (mm)        {mm(est['position_m']):<26}{mm(truth['position_m'])}",
            f"yaw (deg)            {est['yaw_deg']:<26.2f}{truth['yaw_deg']:.2f}",
            f"errors: size {1000 * err['size_m']:.2f} mm, position "
            f"{1000 * err['position_m']:.2f} mm, yaw {err['yaw_deg']:.2f} deg",
        ]
    )


def load_record(path: Path) -> dict[str, Any]:
    """A ``perceive --out`` record (used by ``simulate`` for plans made from the camera)."""
    return dict(json.loads(Path(path).read_text()))
