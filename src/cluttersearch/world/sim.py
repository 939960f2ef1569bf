"""The MuJoCo simulation of a scene: settling, observing, executing joint trajectories.

This is the only module that reads the simulated scene's ground truth (object poses, the
geom-id segmentation), for the `oracle` segmenter, the success check and the tests.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import mujoco
import numpy as np

from ..robot import iiwa7
from ..sensing.camera import intrinsics_from_fov, look_at
from ..sensing.noise import KinectNoise
from ..sensing.render import make_renderer
from ..types import Action, Observation, TrajectorySegment
from .builder import (
    CAMERA_NAME,
    TOP_CAMERA_HEIGHT,
    TOP_CAMERA_NAME,
    PlacedObject,
    build_mjcf,
    place_objects,
)
from .scene import Scene, SceneError

log = logging.getLogger(__name__)

SETTLE_MAX_S = 3.0
SETTLE_SPEED = 0.005  # m/s and rad/s below which objects count as at rest
AFTER_ACTION_SETTLE_S = 1.5
RUNAWAY_SPEED = 50.0  # m/s or rad/s in any joint: the simulation is unstable
SPEED_FRACTION = 0.5  # of the joint speed limits, when tracking a path
MIN_SEGMENT_S = 0.02


class SimulationUnstable(RuntimeError):
    """The physics diverged (NaN or runaway velocities)."""


@dataclass(frozen=True)
class ObjectState:
    label: int
    name: str
    is_target: bool
    position: np.ndarray  # (3,) metres, body origin (reference point), world frame
    bottom_z: float  # metres, lowest point of the collision shape


class SimWorld:
    """A scene in MuJoCo with the iiwa arm; implements the World interface.

    rng drives the jitter (at construction) and the depth noise (every observation).
    renderer: "auto" (OpenGL, else ray casting), "opengl" or "raycast".
    """

    def __init__(self, scene: Scene, rng: np.random.Generator, renderer: str = "auto",
                 depth_noise: str | None = None, timestep: float = 0.002):
        self.scene = scene
        self.rng = rng
        self.objects: list[PlacedObject] = place_objects(scene, rng)
        xml, assets = build_mjcf(scene, self.objects, timestep)
        try:
            self.model = mujoco.MjModel.from_xml_string(xml, assets)
        except ValueError as exc:
            raise SceneError([f"{scene.path or scene.name}: MuJoCo rejected the built model "
                              f"({exc})"]) from exc
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._arm_qadr = np.array([m.jnt_qposadr[m.joint(n).id] for n in iiwa7.JOINT_NAMES])
        self._arm_dofadr = np.array([m.jnt_dofadr[m.joint(n).id] for n in iiwa7.JOINT_NAMES])
        self._finger_qadr = np.array([m.jnt_qposadr[m.joint(f"finger_{s}").id]
                                      for s in ("left", "right")])
        self._arm_act = np.array([m.actuator(f"act_{i}").id for i in range(1, 8)])
        self._finger_act = np.array([m.actuator(f"act_finger_{s}").id for s in ("left", "right")])
        self._body_ids = np.array([m.body(o.body_name).id for o in self.objects])
        self._finger_geoms = {g for g in range(m.ngeom)
                              if m.body(m.geom_bodyid[g]).name.startswith("finger_")}
        # geom id -> ground-truth label (0 for table, robot, floor)
        self.geom_labels = np.zeros(m.ngeom + 1, dtype=np.int32)
        for obj, body in zip(self.objects, self._body_ids, strict=True):
            self.geom_labels[:-1][m.geom_bodyid == body] = obj.label
        self._collision_vertices = [np.vstack([p.vertices for p in o.shape.convex_parts])
                                    for o in self.objects]
        cam = scene.camera
        self.width, self.height = cam.resolution
        self.K = intrinsics_from_fov(self.width, self.height, cam.fov_y)
        self.world_from_camera = look_at(cam.position, cam.look_at)
        self.renderer = make_renderer(m, CAMERA_NAME, self.width, self.height, self.K,
                                      self.world_from_camera, renderer)
        noise = cam.depth_noise if depth_noise is None else depth_noise
        self.noise = KinectNoise() if noise == "kinect" else None
        self.sim_time_s = 0.0
        self._reset_arm()
        try:
            self._settle(SETTLE_MAX_S)
        except SimulationUnstable as exc:
            raise SceneError([f"{scene.path or scene.name}: the scene does not settle ({exc}); "
                              "objects probably overlap too deeply"]) from exc
        self._check_on_table()

    # ----------------------------------------------------------------- state
    @property
    def joint_positions(self) -> np.ndarray:
        """(7,) float64 radians, the arm's current configuration."""
        return self.data.qpos[self._arm_qadr].copy()

    @property
    def target_label(self) -> int:
        return next(o.label for o in self.objects if o.spec.is_target)

    def object_states(self) -> list[ObjectState]:
        out = []
        for obj, body, verts in zip(self.objects, self._body_ids, self._collision_vertices,
                                    strict=True):
            pos = self.data.xpos[body].copy()
            rot = self.data.xmat[body].reshape(3, 3)
            bottom = float(np.min(verts @ rot[2]) + pos[2])
            out.append(ObjectState(obj.label, obj.spec.name, obj.spec.is_target, pos, bottom))
        return out

    def world_from_object(self, label: int) -> np.ndarray:
        """(4, 4) float64: the current pose of object `label`'s body (its shape frame)."""
        for obj, body in zip(self.objects, self._body_ids, strict=True):
            if obj.label == label:
                pose = np.eye(4)
                pose[:3, :3] = self.data.xmat[body].reshape(3, 3)
                pose[:3, 3] = self.data.xpos[body]
                return pose
        raise KeyError(f"no object with label {label}")

    def _reset_arm(self) -> None:
        self.data.qpos[self._arm_qadr] = iiwa7.HOME_CONFIGURATION
        self.data.ctrl[self._arm_act] = iiwa7.HOME_CONFIGURATION
        self.data.qpos[self._finger_qadr] = iiwa7.MAX_OPENING / 2
        self.data.ctrl[self._finger_act] = iiwa7.MAX_OPENING / 2
        mujoco.mj_forward(self.model, self.data)

    # --------------------------------------------------------------- physics
    def _step(self, n: int) -> None:
        for i in range(n):
            mujoco.mj_step(self.model, self.data)
            if i % 25 == 0:
                self._check_stable()
        self._check_stable()
        self.sim_time_s += n * self.model.opt.timestep

    def _check_stable(self) -> None:
        d = self.data
        if not (np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))):
            raise SimulationUnstable("simulation state became NaN")
        speed = float(np.max(np.abs(d.qvel)))
        if speed > RUNAWAY_SPEED:
            raise SimulationUnstable(f"runaway velocity {speed:.1f} (limit {RUNAWAY_SPEED})")

    def _object_speed(self) -> float:
        speeds = [np.max(np.abs(self.data.cvel[b])) for b in self._body_ids]
        return float(max(speeds)) if speeds else 0.0

    def _settle(self, max_s: float) -> None:
        steps = int(0.05 / self.model.opt.timestep)
        elapsed = 0.0
        while elapsed < max_s:
            self._step(steps)
            elapsed += steps * self.model.opt.timestep
            if elapsed >= 0.2 and self._object_speed() < SETTLE_SPEED:
                return

    def _check_on_table(self) -> None:
        ws = self.scene.workspace
        problems = []
        for state in self.object_states():
            x, y, _ = state.position
            if state.bottom_z < -0.02 or not ws.contains_xy(x, y):
                problems.append(f"{self.scene.path or self.scene.name}: object {state.name!r} "
                                f"settled off the table (at {np.round(state.position, 3)})")
        if problems:
            raise SceneError(problems)

    # ---------------------------------------------------------------- acting
    def observe(self) -> Observation:
        rgb, depth, geom_ids = self.renderer.render(self.data)
        labels = self.geom_labels[np.where(geom_ids >= 0, geom_ids, -1)]
        if self.noise is not None:
            depth = self.noise.apply(depth, self.K, self.rng)
        return Observation(rgb=rgb, depth=depth, K=self.K.copy(),
                           world_from_camera=self.world_from_camera.copy(),
                           joint_positions=self.joint_positions,
                           ground_truth_labels=labels.astype(np.int32))

    def set_gripper(self, opening: float) -> None:
        half = float(np.clip(opening / 2, 0.0, iiwa7.MAX_OPENING / 2))
        self.data.ctrl[self._finger_act] = half

    def follow(self, segment: TrajectorySegment) -> None:
        """Track a joint path with the position servos, then hold for segment.hold_s."""
        if segment.gripper_opening is not None:
            self.set_gripper(segment.gripper_opening)
        dt = self.model.opt.timestep
        current = self.data.ctrl[self._arm_act].copy()
        limits = iiwa7.JOINT_SPEED_LIMITS * SPEED_FRACTION
        for waypoint in np.asarray(segment.joint_path, dtype=np.float64):
            duration = max(float(np.max(np.abs(waypoint - current) / limits)), MIN_SEGMENT_S)
            n = max(1, int(round(duration / dt)))
            for k in range(1, n + 1):
                self.data.ctrl[self._arm_act] = current + (waypoint - current) * (k / n)
                mujoco.mj_step(self.model, self.data)
                if k % 25 == 0:
                    self._check_stable()
            self.sim_time_s += n * dt
            current = waypoint
        self._step(max(1, int(round((0.15 + segment.hold_s) / dt))))

    def execute(self, action: Action) -> None:
        """Run every segment of the action, then let the scene settle."""
        for segment in action.segments:
            self.follow(segment)
        self._settle(AFTER_ACTION_SETTLE_S)

    # ---------------------------------------------------------------- status
    def held_labels(self) -> set[int]:
        """Labels of objects touched by both fingers."""
        touching: dict[int, set[int]] = {}
        for i in range(self.data.ncon):
            c = self.data.contact[i]
            for a, b in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
                if a in self._finger_geoms:
                    label = int(self.geom_labels[b])
                    if label:
                        touching.setdefault(label, set()).add(a)
        return {label for label, fingers in touching.items() if len(fingers) >= 2}

    def target_lifted(self, height: float = 0.10) -> bool:
        """Success check: the target is held by both fingers with its lowest point at least
        `height` metres above the table."""
        target = next(s for s in self.object_states() if s.is_target)
        return target.bottom_z >= height and self.target_label in self.held_labels()

    def target_in_workspace(self) -> bool:
        target = next(s for s in self.object_states() if s.is_target)
        x, y, _ = target.position
        return self.scene.workspace.contains_xy(x, y) and target.bottom_z > -0.02

    def render_top(self, width: int = 640, height: int = 480) -> np.ndarray:
        """(H, W, 3) uint8 view from straight above the table, robot at the top of the image."""
        ws = self.scene.workspace
        centre = ((ws.x[0] + ws.x[1]) / 2, (ws.y[0] + ws.y[1]) / 2)
        K = intrinsics_from_fov(width, height, 50.0)
        pose = look_at((*centre, TOP_CAMERA_HEIGHT), (*centre, 0.0), up=(1.0, 0.0, 0.0))
        renderer = make_renderer(self.model, TOP_CAMERA_NAME, width, height, K, pose,
                                 "raycast" if self.renderer.name == "mujoco-raycast" else "auto")
        rgb = renderer.render(self.data)[0]
        renderer.close()
        return rgb

    def close(self) -> None:
        self.renderer.close()
