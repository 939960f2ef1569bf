"""Build a MuJoCo model (MJCF + mesh assets) from a scene: table, objects, arm, camera.

Collision bits: objects and table contype 1 / conaffinity 3; robot geoms contype 2 /
conaffinity 0, so the robot touches objects and table but not itself; the robot's frame
contype 1 / conaffinity 1 touches objects, not the robot (the planner keeps the arms clear of
it). Visual meshes (group 1) never collide; convex collision parts (group 3) are not drawn.
The robot and its frame are drawn in group 2, so rays can be cast against them alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from ..robot import iiwa7
from ..robot.model import FLOOR_Z, RobotModel
from ..sensing.camera import look_at
from .meshes import load_mesh_object
from .scene import ObjectSpec, Scene
from .shapes import ShapeMesh, build_shape

DENSITY = 500.0  # kg/m^3, default object density (scene-format.md)
TABLE_MARGIN = 0.05  # metres of table beyond the workspace on every side
TABLE_THICKNESS = 0.03
OBJECT_FRICTION = "0.9 0.01 0.002"  # sliding, torsional, rolling (condim 6)
CAMERA_NAME = "head_camera"
TOP_CAMERA_NAME = "top_camera"
TOP_CAMERA_HEIGHT = 1.6  # metres above the table centre, looking straight down


@dataclass
class PlacedObject:
    """An object of the built model. label: its ground-truth segment id (1..N)."""

    spec: ObjectSpec
    label: int
    shape: ShapeMesh
    body_name: str
    pos: np.ndarray  # (3,) metres, initial body position (the reference point)
    quat: np.ndarray  # (4,) w, x, y, z
    mass: float


def object_geometry(spec: ObjectSpec) -> ShapeMesh:
    """The object's mesh and convex parts in its reference frame."""
    if spec.shape is not None:
        return build_shape(spec.shape, spec.params)
    assert spec.mesh is not None
    return load_mesh_object(spec.mesh, spec.mesh_path, spec.scale)


def _pose(spec: ObjectSpec, shape: ShapeMesh, dx: float, dy: float, dyaw_deg: float
          ) -> tuple[np.ndarray, np.ndarray]:
    rotation = Rotation.from_euler("ZYX", [spec.yaw + dyaw_deg, spec.pitch, spec.roll],
                                   degrees=True)
    if len(spec.position) == 3:
        z = spec.position[2]
    else:  # rest the lowest point of the rotated shape on the table (plus 1 mm)
        z = -float(np.min(rotation.apply(shape.mesh.vertices)[:, 2])) + 0.001
    pos = np.array([spec.position[0] + dx, spec.position[1] + dy, z])
    q = rotation.as_quat()  # x, y, z, w
    return pos, np.array([q[3], q[0], q[1], q[2]])


def place_objects(scene: Scene, rng: np.random.Generator | None) -> list[PlacedObject]:
    """Load every object and draw its jittered pose (no jitter when rng is None)."""
    placed = []
    for label, spec in enumerate(scene.all_objects, start=1):
        shape = object_geometry(spec)
        dx = dy = dyaw = 0.0
        if rng is not None:
            dx, dy = rng.uniform(-scene.jitter.position, scene.jitter.position, size=2)
            dyaw = rng.uniform(-scene.jitter.yaw, scene.jitter.yaw)
        pos, quat = _pose(spec, shape, float(dx), float(dy), float(dyaw))
        volume = shape.mesh.volume if shape.mesh.is_watertight else sum(
            p.volume for p in shape.convex_parts)
        mass = spec.mass if spec.mass is not None else DENSITY * abs(float(volume))
        placed.append(PlacedObject(spec, label, shape, f"object_{label}", pos, quat, mass))
    return placed


def _inertial_xml(parts: list[trimesh.Trimesh], mass: float) -> str:
    """<inertial> of a body made of convex parts of uniform density and total `mass` (kg)."""
    volumes = np.array([max(abs(p.volume), 1e-9) for p in parts])
    centres = np.array([p.center_mass if p.is_watertight else p.centroid for p in parts])
    com = (volumes[:, None] * centres).sum(0) / volumes.sum()
    inertia = np.zeros((3, 3))
    for p, vol, c in zip(parts, volumes, centres, strict=True):
        m = mass * vol / volumes.sum()
        local = p.moment_inertia * (m / max(p.mass, 1e-12)) if p.is_watertight else np.eye(3) * (
            m * np.sum(p.extents**2) / 12.0)
        r = c - com
        inertia += local + m * (np.dot(r, r) * np.eye(3) - np.outer(r, r))
    full = inertia + np.eye(3) * 1e-8  # keeps thin parts strictly positive definite
    return (f'<inertial pos="{com[0]:.6f} {com[1]:.6f} {com[2]:.6f}" mass="{mass:.6f}" '
            f'fullinertia="{full[0, 0]:.3e} {full[1, 1]:.3e} {full[2, 2]:.3e} {full[0, 1]:.3e} '
            f'{full[0, 2]:.3e} {full[1, 2]:.3e}"/>')


def _object_xml(obj: PlacedObject, assets: dict[str, bytes]) -> tuple[list[str], str]:
    """One object's <mesh> assets (added to `assets` as binary STL) and its free <body>: a
    visual mesh and one collision geom per convex part."""
    vis_name = f"{obj.body_name}_visual.stl"
    assets[vis_name] = trimesh.exchange.stl.export_stl(obj.shape.mesh)
    mesh_xml = [f'<mesh name="{obj.body_name}_visual" file="{vis_name}"/>']
    rgba = " ".join(f"{c / 255:.4f}" for c in obj.spec.color) + " 1"
    geoms = [f'<geom class="visual" type="mesh" mesh="{obj.body_name}_visual" '
             f'rgba="{rgba}" name="{obj.body_name}_visual"/>']
    for k, part in enumerate(obj.shape.convex_parts):
        name = f"{obj.body_name}_part{k}"
        assets[f"{name}.stl"] = trimesh.exchange.stl.export_stl(part)
        mesh_xml.append(f'<mesh name="{name}" file="{name}.stl"/>')
        geoms.append(f'<geom class="collision" type="mesh" mesh="{name}" name="{name}"/>')
    p, q = obj.pos, obj.quat
    body = (f'<body name="{obj.body_name}" pos="{p[0]:.6f} {p[1]:.6f} {p[2]:.6f}" '
            f'quat="{q[0]:.8f} {q[1]:.8f} {q[2]:.8f} {q[3]:.8f}">\n'
            f'  <freejoint name="{obj.body_name}_joint"/>\n'
            f'  {_inertial_xml(obj.shape.convex_parts, obj.mass)}\n  '
            + "\n  ".join(geoms) + "\n</body>")
    return mesh_xml, body


def build_mjcf(scene: Scene, placed: list[PlacedObject], robot: RobotModel,
               timestep: float = 0.002) -> tuple[str, dict[str, bytes]]:
    """The scene's MJCF text and its mesh assets (binary STL bytes by file name)."""
    assets: dict[str, bytes] = {}
    mesh_xml, body_xml = [], []
    for obj in placed:
        meshes, body = _object_xml(obj, assets)
        mesh_xml += meshes
        body_xml.append(body)
    ws = scene.workspace
    table_half = ((ws.x[1] - ws.x[0]) / 2 + TABLE_MARGIN, (ws.y[1] - ws.y[0]) / 2 + TABLE_MARGIN)
    table_centre = ((ws.x[0] + ws.x[1]) / 2, (ws.y[0] + ws.y[1]) / 2)
    cam = scene.camera
    world_from_camera = look_at(cam.position, cam.look_at)
    right, down = world_from_camera[:3, 0], world_from_camera[:3, 1]
    up = -down
    width, height = cam.image_size
    xml = f"""<mujoco model="cluttersearch_{scene.name}">
  <compiler angle="degree" inertiafromgeom="false" autolimits="true"/>
  <option timestep="{timestep}" integrator="implicitfast" cone="elliptic" impratio="5"
          noslip_iterations="3"/>
  <size memory="64M"/>
  <visual>
    <global offwidth="{max(width, 640)}" offheight="{max(height, 480)}"/>
    <quality shadowsize="2048"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.45 0.45 0.45" specular="0.05 0.05 0.05"/>
    <map znear="0.01" zfar="20"/>
  </visual>
  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1"/>
    </default>
    <default class="collision">
      <geom contype="1" conaffinity="3" group="3" friction="{OBJECT_FRICTION}" condim="6"
            solref="0.004 1" solimp="0.95 0.99 0.001"/>
    </default>
    <default class="table">
      <geom contype="1" conaffinity="3" group="0" friction="0.5 0.005 0.0001"/>
    </default>
    {iiwa7.robot_defaults_xml()}
    <default class="frame">
      <geom contype="1" conaffinity="1" group="2"/>
    </default>
  </default>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.3 0.3 0.32" rgb2="0.25 0.25 0.27"
             width="256" height="256"/>
    <material name="floor" texture="grid" texrepeat="8 8"/>
    {chr(10).join(mesh_xml)}
  </asset>
  <worldbody>
    <light name="key" pos="0.5 0.3 2.0" dir="-0.3 -0.2 -1" directional="true"
           diffuse="0.5 0.5 0.5" castshadow="false"/>
    <geom name="floor" type="plane" size="3 3 0.1" pos="0 0 {FLOOR_Z}" material="floor"
          contype="1" conaffinity="3"/>
    <geom name="table" class="table" type="box" size="{table_half[0]} {table_half[1]}
          {TABLE_THICKNESS / 2}" pos="{table_centre[0]} {table_centre[1]}
          {-TABLE_THICKNESS / 2}" rgba="0.78 0.7 0.58 1"/>
    <camera name="{CAMERA_NAME}" pos="{cam.position[0]} {cam.position[1]} {cam.position[2]}"
            xyaxes="{right[0]:.8f} {right[1]:.8f} {right[2]:.8f} {up[0]:.8f} {up[1]:.8f}
            {up[2]:.8f}" fovy="{cam.fov_y}"/>
    <camera name="{TOP_CAMERA_NAME}" pos="{table_centre[0]} {table_centre[1]} {TOP_CAMERA_HEIGHT}"
            xyaxes="0 -1 0 1 0 0" fovy="50"/>
{robot.worldbody_xml()}
    {chr(10).join(body_xml)}
  </worldbody>
  <actuator>
{robot.actuators_xml()}
  </actuator>
</mujoco>"""
    return xml, assets
