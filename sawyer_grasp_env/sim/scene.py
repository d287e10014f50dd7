"""The simulated world: table, the Sawyer with its gripper, and the object, in one BulletClient."""

from __future__ import annotations

import atexit
import contextlib
import hashlib
import os
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from sawyer_grasp_env.robot.urdf import NEUTRAL, GripperGeometry, sawyer_urdf
from sawyer_grasp_env.sim.config import SimConfig

ARM_JOINTS = tuple(f"right_j{i}" for i in range(7))
FINGER_JOINTS = ("right_gripper_l_finger_joint", "right_gripper_r_finger_joint")


def cache_dir() -> Path:
    """Where generated URDFs and convex decompositions are kept (``SAWYER_GRASP_CACHE``)."""
    root = os.environ.get("SAWYER_GRASP_CACHE") or Path.home() / ".cache" / "sawyer-grasp"
    path = Path(root)
    path.mkdir(parents=True, exist_ok=True)
    return path


def _atomic_write(path: Path, data: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    with os.fdopen(fd, "w") as fh:
        fh.write(data)
    os.replace(tmp, path)


@contextlib.contextmanager
def quiet_stdout() -> Iterator[None]:
    """Silence output written to file descriptor 1 (by C code too) inside the block."""
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        _flush_c_stdio()
        os.dup2(saved, 1)
        os.close(devnull)
        os.close(saved)


def _flush_c_stdio() -> None:
    """Flush C stdio buffers, so text printed by C code inside the block is dropped with it."""
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):  # no libc symbols (not Linux/macOS): nothing to flush
        pass


def c_stdout_to_stderr() -> None:
    """From now on, text that C code writes to file descriptor 1 goes to stderr, while Python's
    ``sys.stdout`` keeps writing to the real standard output.

    PyBullet prints its build time from C at unpredictable moments (import, connect, exit); a
    command whose standard output is machine-read (``--json``) calls this first. It does nothing
    when ``sys.stdout`` is not file descriptor 1 (already redirected, or captured by a test).
    """
    try:
        if sys.stdout.fileno() != 1:
            return
    except (AttributeError, OSError, ValueError):
        return
    sys.stdout.flush()
    real_stdout = os.dup(1)
    os.dup2(2, 1)
    sys.stdout = os.fdopen(real_stdout, "w", buffering=1)


_SILENCED = False


def silence_stdout_at_exit() -> None:
    """PyBullet prints its build time again while the process exits, after Python is done; send
    file descriptor 1 to /dev/null by then so that machine-read output (``--json``) stays clean."""
    global _SILENCED
    if _SILENCED:
        return
    _SILENCED = True

    def _silence() -> None:
        sys.stdout.flush()
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 1)
        _flush_c_stdio()

    atexit.register(_silence)


def robot_urdf_path(gripper: GripperGeometry) -> Path:
    """The generated robot URDF for this gripper, written once per distinct text."""
    text = sawyer_urdf(gripper)
    path = cache_dir() / f"sawyer-{hashlib.sha256(text.encode()).hexdigest()[:16]}.urdf"
    if not path.exists():
        _atomic_write(path, text)
    return path


def object_collision_file(mesh: trimesh.Trimesh, client: Any) -> Path:
    """Convex parts of ``mesh`` as an OBJ PyBullet loads as a compound, cached by mesh hash.

    A convex mesh (volume within 1 % of its hull's) is its own hull; a concave one is split by
    PyBullet's V-HACD.
    """
    digest = hashlib.sha256(
        np.ascontiguousarray(mesh.vertices).tobytes() + np.ascontiguousarray(mesh.faces).tobytes()
    ).hexdigest()[:16]
    out = cache_dir() / f"collision-{digest}.obj"
    if out.exists():
        return out
    hull = mesh.convex_hull
    if mesh.is_watertight and mesh.volume >= 0.99 * hull.volume:
        _atomic_write(out, trimesh.exchange.obj.export_obj(hull))
        return out
    src = cache_dir() / f"source-{digest}.obj"
    _atomic_write(src, trimesh.exchange.obj.export_obj(mesh))
    tmp = out.with_name(f".{out.name}.tmp.obj")
    log = out.with_suffix(".log")
    with quiet_stdout():  # V-HACD prints its progress from C
        client.vhacd(str(src), str(tmp), str(log), resolution=200000, maxNumVerticesPerCH=64)
    os.replace(tmp, out)
    return out


@dataclass
class SceneIds:
    """PyBullet ids of the scene's bodies, joints and links."""

    robot: int
    table: int
    obj: int
    arm: list[int]
    fingers: list[int]
    finger_links: list[int]
    tip_link: int
    lower: np.ndarray
    upper: np.ndarray
    obj_shapes: tuple[int, int]


def build_scene(client: Any, mesh: trimesh.Trimesh, cfg: SimConfig) -> SceneIds:
    """Load the table, robot and object; the object rests on the table at ``cfg.object_xy``."""
    c = client
    c.resetSimulation()
    c.setGravity(0, 0, -9.81)
    c.setTimeStep(cfg.time_step)
    c.setPhysicsEngineParameter(numSolverIterations=50, enableConeFriction=1)
    half = (0.6, 0.8, 0.05)
    table_shape = c.createCollisionShape(c.GEOM_BOX, halfExtents=half)
    table_vis = c.createVisualShape(c.GEOM_BOX, halfExtents=half, rgbaColor=(0.8, 0.7, 0.55, 1))
    table = c.createMultiBody(0, table_shape, table_vis, (0.75, 0.0, cfg.table_height - half[2]))
    gripper = GripperGeometry(slot=cfg.finger_slot, finger_effort=cfg.grip_force)
    robot = c.loadURDF(
        str(robot_urdf_path(gripper)), useFixedBase=True, flags=c.URDF_USE_INERTIA_FROM_FILE
    )
    names = {c.getJointInfo(robot, i)[1].decode(): i for i in range(c.getNumJoints(robot))}
    links = {c.getJointInfo(robot, i)[12].decode(): i for i in range(c.getNumJoints(robot))}
    arm = [names[n] for n in ARM_JOINTS]
    fingers = [names[n] for n in FINGER_JOINTS]
    lower = np.array([c.getJointInfo(robot, j)[8] for j in arm])
    upper = np.array([c.getJointInfo(robot, j)[9] for j in arm])
    for j, q in zip(arm, NEUTRAL, strict=True):
        c.resetJointState(robot, j, q)
    finger_links = [links["right_gripper_l_finger"], links["right_gripper_r_finger"]]
    for link in finger_links:
        c.changeDynamics(
            robot, link, lateralFriction=1.0, spinningFriction=1.0, rollingFriction=0.0
        )
    c.changeDynamics(table, -1, lateralFriction=1.0, spinningFriction=1.0)
    obj, shapes = _load_object(c, mesh, cfg)
    tip = links["right_gripper_tip"]
    return SceneIds(robot, table, obj, arm, fingers, finger_links, tip, lower, upper, shapes)


def _load_object(c: Any, mesh: trimesh.Trimesh, cfg: SimConfig) -> tuple[int, tuple[int, int]]:
    collision = object_collision_file(mesh, c)
    visual = cache_dir() / f"visual-{collision.stem.split('-', 1)[1]}.obj"
    if not visual.exists():
        _atomic_write(visual, trimesh.exchange.obj.export_obj(mesh))
    com = np.asarray(mesh.center_mass if mesh.is_watertight else mesh.centroid)
    shape = c.createCollisionShape(
        c.GEOM_MESH, fileName=str(collision), collisionFramePosition=-com
    )
    vis = c.createVisualShape(
        c.GEOM_MESH, fileName=str(visual), visualFramePosition=-com, rgbaColor=(0.2, 0.45, 0.85, 1)
    )
    yaw = cfg.object_yaw
    quat = (0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2))
    R = np.array([[np.cos(yaw), -np.sin(yaw), 0], [np.sin(yaw), np.cos(yaw), 0], [0, 0, 1]])
    origin = np.array(
        [cfg.object_xy[0], cfg.object_xy[1], cfg.table_height - mesh.bounds[0, 2] + 5e-4]
    )
    body = c.createMultiBody(cfg.object_mass, shape, vis, origin + R @ com, quat)
    set_object_dynamics(c, body, cfg.object_mass, cfg.lateral_friction, cfg.spinning_friction)
    return int(body), (int(shape), int(vis))


def set_object_dynamics(c: Any, body: int, mass: float, friction: float, spinning: float) -> None:
    """Mass (kg), Coulomb and spinning friction of the object body."""
    c.changeDynamics(
        body,
        -1,
        mass=mass,
        lateralFriction=friction,
        spinningFriction=spinning,
        rollingFriction=0.0,
        restitution=0.0,
    )
