"""The simulated world: table, the Sawyer with its gripper, and the object, in one BulletClient."""

from __future__ import annotations

import functools
import hashlib
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from meshes.mass import mass_frame
from robot_core.robot import JOINT_NAMES
from sawyer_grasp_env.robot.urdf import NEUTRAL, GripperGeometry, sawyer_urdf
from sawyer_grasp_env.sim.collision_shape import collision_shape, mesh_digest, read_parts
from sawyer_grasp_env.sim.config import SimConfig
from sawyer_grasp_env.sim.process import atomic_write_text, cache_dir

#: Largest convex part (vertices) for which the separating-axis contact test is switched on.
SAT_MAX_VERTICES = 64
FINGER_JOINTS = ("right_gripper_l_finger_joint", "right_gripper_r_finger_joint")


def robot_urdf_path(gripper: GripperGeometry) -> Path:
    """The generated robot URDF for this gripper, written once per distinct text."""
    text = sawyer_urdf(gripper)
    path = cache_dir() / f"sawyer-{hashlib.sha256(text.encode()).hexdigest()[:16]}.urdf"
    if not path.exists():
        atomic_write_text(path, text)
    return path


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
    obj_shapes: ObjectModel
    finger_stroke: float


def build_scene(
    client: Any, mesh: trimesh.Trimesh, cfg: SimConfig, visuals: bool = True
) -> SceneIds:
    """Load the table, robot and object; the object rests on the table at ``cfg.object_xy``.
    Without ``visuals`` the object has no visual mesh: cameras do not see it, and each
    attempt's new body costs a few ms less (the renderer copies a visual mesh into every
    body)."""
    c = client
    c.resetSimulation()
    c.setGravity(0, 0, -9.81)
    c.setTimeStep(cfg.time_step)
    # Bullet orders overlapping pairs by memory address unless told otherwise, so an attempt's
    # contact order (and at the edge of success its outcome) would depend on what ran before.
    # Pyramid friction: Bullet's implicit cone resists any twist at a one-point contact, so
    # torsion could never slip (ContactPhysics, sim.torsion).
    c.setPhysicsEngineParameter(
        numSolverIterations=cfg.physics.solver_iterations,
        enableConeFriction=0,
        deterministicOverlappingPairs=1,
    )
    half = (0.6, 0.8, 0.05)
    table_shape = c.createCollisionShape(c.GEOM_BOX, halfExtents=half)
    table_vis = c.createVisualShape(c.GEOM_BOX, halfExtents=half, rgbaColor=(0.8, 0.7, 0.55, 1))
    table = c.createMultiBody(0, table_shape, table_vis, (0.75, 0.0, cfg.table_height - half[2]))
    gripper = GripperGeometry(finger_effort=cfg.grip_force, shape=cfg.gripper)
    robot = c.loadURDF(
        str(robot_urdf_path(gripper)),
        useFixedBase=True,
        flags=c.URDF_USE_INERTIA_FROM_FILE | c.URDF_INITIALIZE_SAT_FEATURES,
    )
    names = {c.getJointInfo(robot, i)[1].decode(): i for i in range(c.getNumJoints(robot))}
    links = {c.getJointInfo(robot, i)[12].decode(): i for i in range(c.getNumJoints(robot))}
    arm = [names[n] for n in JOINT_NAMES]
    fingers = [names[n] for n in FINGER_JOINTS]
    lower = np.array([c.getJointInfo(robot, j)[8] for j in arm])
    upper = np.array([c.getJointInfo(robot, j)[9] for j in arm])
    for j, q in zip(arm, NEUTRAL, strict=True):
        c.resetJointState(robot, j, q)
    finger_links = [links["right_gripper_l_finger"], links["right_gripper_r_finger"]]
    # Coulomb 1 at pads and table, so the object's coefficient is the pair's (ContactPhysics);
    # spinning friction stays 0: Bullet ignores it at multibody contacts (sim.torsion)
    for link in finger_links:
        c.changeDynamics(
            robot, link, lateralFriction=1.0, spinningFriction=0.0, rollingFriction=0.0
        )
    c.changeDynamics(table, -1, lateralFriction=1.0, spinningFriction=0.0)
    obj, shapes = _load_object(c, mesh, cfg, visuals)
    tip = links["right_gripper_tip"]
    return SceneIds(
        robot,
        table,
        obj,
        arm,
        fingers,
        finger_links,
        tip,
        lower,
        upper,
        shapes,
        cfg.gripper.finger_stroke,
    )


def _load_object(
    c: Any, mesh: trimesh.Trimesh, cfg: SimConfig, visuals: bool
) -> tuple[int, ObjectModel]:
    shapes = object_model(c, mesh, cfg, visuals)
    # Bullet's separating-axis test gives a flat pad on a flat face its full contact patch (GJK
    # adds one point per step), but its cost grows fast with the part size: a 256-vertex part
    # made one pawn attempt take a minute. So: SAT for objects made of small parts only.
    c.setPhysicsEngineParameter(enableSAT=int(shapes.use_sat))
    yaw = cfg.object_yaw
    T_world_obj = np.eye(4)
    T_world_obj[:2, :2] = [[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]
    T_world_obj[:3, 3] = (
        cfg.object_xy[0],
        cfg.object_xy[1],
        cfg.table_height - mesh.bounds[0, 2] + 5e-4,
    )
    body = create_object_body(c, shapes, T_world_obj, cfg.object_mass, cfg.contact.friction)
    return body, shapes


@dataclass(frozen=True)
class ObjectModel:
    """The object as PyBullet loads it: a URDF with one collision element per convex part.

    Attributes
    ----------
    urdf : Path
    T_obj_body : (4, 4) float
        The body (link) frame in the mesh frame: the principal inertia frame, origin at the
        centre of mass.
    inertia : (3,) float
        Principal moments of inertia per kilogram of mass, m^2 (scaled by the mass in use).
    max_part_vertices : int
        Vertices of the largest convex part.
    """

    urdf: Path
    T_obj_body: np.ndarray
    inertia: np.ndarray
    max_part_vertices: int

    @property
    def use_sat(self) -> bool:
        """Whether Bullet's separating-axis contact test is used for this object (small parts)."""
        return self.max_part_vertices <= SAT_MAX_VERTICES


def object_model(
    c: Any, mesh: trimesh.Trimesh, cfg: SimConfig, visuals: bool = True
) -> ObjectModel:
    """The fitted collision compound and (with ``visuals``) the visual mesh of ``mesh`` in a
    URDF whose link frame is the mesh's principal inertia frame.

    A URDF rather than ``createCollisionShape``: only URDF loading initializes the polyhedral
    features Bullet's separating-axis test needs (``enableSAT``), and without them a flat pad
    on a flat face gets one or two contact points instead of the patch's corners.
    """
    shape = collision_shape(mesh, cache_dir(), cfg.decomposition, c)
    visual = cache_dir() / f"visual-{mesh_digest(mesh)}.obj"
    if not visual.exists():
        atomic_write_text(visual, trimesh.exchange.obj.export_obj(mesh))
    frame = mass_frame(mesh, 1.0)
    T_body_obj = np.linalg.inv(frame.T_obj_principal)
    looks = shape.part_paths if cfg.show_collision else [visual]
    if not visuals:
        looks = []
    text = object_urdf(shape.part_paths, looks, T_body_obj, frame.inertia)
    path = cache_dir() / f"object-{hashlib.sha256(text.encode()).hexdigest()[:16]}.urdf"
    if not path.exists():
        atomic_write_text(path, text)
    largest = largest_part(shape.path)
    return ObjectModel(path, frame.T_obj_principal, frame.inertia, largest)


@functools.lru_cache(maxsize=4096)
def largest_part(path: Path) -> int:
    """Vertices of the largest convex part of a cached compound. The file is named by its
    content's cache key and never rewritten, so the count is kept for the process: an env
    that draws many objects rebuilds a simulator at most resets, and re-reading every part
    cost about 45 ms of each (half the rebuild)."""
    return max(len(part.vertices) for part in read_parts(path))


_PALETTE = ("0.2 0.45 0.85 1", "0.9 0.5 0.1 1", "0.3 0.7 0.3 1", "0.8 0.25 0.3 1", "0.6 0.4 0.8 1")


def object_urdf(
    parts: list[Path], visuals: list[Path], T_body_obj: np.ndarray, inertia: np.ndarray
) -> str:
    """URDF text of a one-link object: unit mass (set at load), principal ``inertia`` (per kg),
    each collision part and each visual mesh placed at ``T_body_obj``; visual ``i`` gets colour
    ``i`` of a small palette (so collision parts shown as visuals are told apart)."""
    xyz = " ".join(f"{v:.12g}" for v in T_body_obj[:3, 3])
    rpy = " ".join(f"{v:.12g}" for v in Rotation.from_matrix(T_body_obj[:3, :3]).as_euler("xyz"))
    robot = ET.Element("robot", name="object")
    link = ET.SubElement(robot, "link", name="object")
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
    ET.SubElement(inertial, "mass", value="1")
    ixx, iyy, izz = (f"{v:.9g}" for v in inertia)
    ET.SubElement(inertial, "inertia", ixx=ixx, iyy=iyy, izz=izz, ixy="0", ixz="0", iyz="0")
    for tag, files in (("visual", visuals), ("collision", parts)):
        for i, f in enumerate(files):
            node = ET.SubElement(link, tag)
            ET.SubElement(node, "origin", xyz=xyz, rpy=rpy)
            ET.SubElement(ET.SubElement(node, "geometry"), "mesh", filename=str(f))
            if tag == "visual":
                ET.SubElement(
                    ET.SubElement(node, "material", name=f"object{i}"),
                    "color",
                    rgba=_PALETTE[i % len(_PALETTE)],
                )
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode")


def create_object_body(
    c: Any, model: ObjectModel, T_world_obj: np.ndarray, mass: float, friction: float
) -> int:
    """A new object body whose mesh frame is at ``T_world_obj``: ``mass`` kg with the mesh's
    inertia, Coulomb ``friction`` (see :class:`ContactPhysics`)."""
    T_world_body = np.asarray(T_world_obj, dtype=float) @ model.T_obj_body
    quat = Rotation.from_matrix(T_world_body[:3, :3]).as_quat().tolist()
    body = int(
        c.loadURDF(
            str(model.urdf),
            T_world_body[:3, 3].tolist(),
            quat,
            # polyhedral features are costly for large parts and only needed by the SAT test
            flags=c.URDF_INITIALIZE_SAT_FEATURES if model.use_sat else 0,
        )
    )
    c.changeDynamics(
        body,
        -1,
        mass=mass,
        localInertiaDiagonal=(mass * model.inertia).tolist(),
        lateralFriction=friction,
        spinningFriction=0.0,
        rollingFriction=0.0,
        restitution=0.0,
    )
    return body
