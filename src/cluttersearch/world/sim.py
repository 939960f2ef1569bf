"""The MuJoCo simulation of a scene: settling, observing, executing joint trajectories.

This is the only module that reads the simulated scene's ground truth (object poses, the
geom-id segmentation), for the `oracle` segmenter, the `oracle-target` reference, the
referee (`SimReferee`: success and failure) and the tests.
"""

from __future__ import annotations

import hashlib
import logging
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass

import mujoco
import numpy as np

from ..robot.model import ExecutionConfig, RobotModel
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
from .settings import SimulationConfig

log = logging.getLogger(__name__)

SETTLE_MAX_S = 3.0
SETTLE_SPEED = 0.005  # m/s and rad/s below which objects count as at rest
AFTER_ACTION_SETTLE_S = 1.5
RUNAWAY_SPEED = 50.0  # m/s or rad/s in any joint: the simulation is unstable
SPEED_FRACTION = 0.5  # of the joint speed limits, when tracking a path near objects
FREE_SPACE_SEGMENTS = ("approach-path", "approach", "return-home")
"""The segments an arm moves in free space: the planned approach from home to above the
object, and the way home after the retreat."""
SEGMENTS_AT_FREE_SPEED = {"free": FREE_SPACE_SEGMENTS, "home": ("return-home",),
                          "clear": ("return-home",)}
"""The segments at ExecutionConfig.free_speed_fraction, by ExecutionConfig.fast_segments
("clear" also runs a segment's waypoints up to its clear_until at that speed)."""
MIN_SEGMENT_S = 0.02
STALL_RAD = 0.1
"""Radians between an arm's servo target and its joints at which it counts as blocked (the
stall guard, SimWorld(stall_guard=True)), at SPEED_FRACTION of the speed limits: free motion
and ordinary pushes lag by at most 0.02-0.05 (0.07 in the fourth joint); an arm driven into a
pile it cannot move lags by 0.2 and more. A servo's lag grows with the speed it tracks
(measured on a free joint move: 0.022 rad at 0.5 of the limits, 0.033 at 0.75, 0.044 at
1.0), so at a higher speed the threshold scales with it (`stall_threshold`)."""
STALL_CHECK_STEPS = 25
"""Physics steps between two looks of the stall guard, counted as robot.model.STALL_CHECKS says
(ExecutionConfig.stall_checks): "waypoint" (the default, as 0.5.0-0.8.0) between two
waypoints, so a path whose waypoints lie fewer steps apart is never checked (at full speed
in free space a hand driven 10 cm into the table was not stopped); "segment" over the whole
segment, against `stall_threshold` of the speed tracked."""
STALL_LIFT = 0.12  # metres the hand lifts from where a stalled primitive stopped
PHYSICS = ("sleep", "awake")
"""How the simulation treats objects at rest once the scene has settled: "sleep" (default)
lets MuJoCo put every body tree whose speed stays under `SLEEP_TOLERANCE` to sleep, skipping
its dynamics and contacts until something awake touches it (mjENBL_SLEEP; about 5x faster
execution, docs/benchmarks.md); "awake" simulates every body at every step (the physics before
0.2.0, kept as the reference)."""
SLEEP_TOLERANCE = 0.001  # m/s and rad/s, MuJoCo's default


def stall_threshold(speed_fraction: float) -> float:
    """Radians of servo lag at which the stall guard stops an arm tracking a path at
    `speed_fraction` of its speed limits: STALL_RAD at SPEED_FRACTION, proportional to the
    speed above it (never below STALL_RAD)."""
    return STALL_RAD * max(1.0, speed_fraction / SPEED_FRACTION)


class SimulationUnstable(RuntimeError):
    """The physics diverged (NaN or runaway velocities)."""


@dataclass(frozen=True)
class ObjectState:
    label: int
    name: str
    is_target: bool
    position: np.ndarray  # (3,) metres, body origin (reference point), world frame
    bottom_z: float  # metres, lowest point of the collision shape


@dataclass
class _ArmIndices:
    """Where one arm lives in the simulation's model (qpos addresses, actuator ids)."""

    qadr: np.ndarray  # (7,)
    finger_qadr: np.ndarray  # (2,)
    act: np.ndarray  # (7,)
    finger_act: np.ndarray  # (2,)
    finger_geoms: frozenset[int]


ROBOT_GROUP = np.array([0, 0, 1, 0, 0, 0], dtype=np.uint8)  # the robot and its frame
TABLE_CHECK_XY = ((-0.4, 0.4), (-0.4, 0.4))  # metres: the table area the robot must not hide


TRUTH_POINT_SPACING = 0.005  # metres between the ground-truth points inside an object


_inside_memo: OrderedDict[bytes, np.ndarray] = OrderedDict()
INSIDE_MEMO_SIZE = 256  # meshes whose inside points are kept per process


def points_inside(mesh) -> np.ndarray:
    """(N, 3) float64 points on a TRUTH_POINT_SPACING grid inside a trimesh's solid, in its
    own frame (its vertices when none, or every grid point of a mesh that is not closed).
    Kept per process by the mesh's vertices and faces: trimesh's `contains` costs about
    40 ms an object, and a campaign builds the same objects for every episode."""
    key = hashlib.sha256(np.ascontiguousarray(mesh.vertices, np.float64).tobytes()
                         + np.ascontiguousarray(mesh.faces, np.int64).tobytes()).digest()
    if key in _inside_memo:
        _inside_memo.move_to_end(key)
        return _inside_memo[key].copy()
    lo, hi = mesh.bounds
    step = TRUTH_POINT_SPACING
    axes = [np.arange(a + step / 2, b, step) for a, b in zip(lo, hi, strict=True)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    inside = mesh.contains(grid) if mesh.is_watertight else np.ones(len(grid), bool)
    points = grid[inside] if np.any(inside) else np.array(mesh.vertices, np.float64)
    _inside_memo[key] = points
    while len(_inside_memo) > INSIDE_MEMO_SIZE:
        _inside_memo.popitem(last=False)
    return points.copy()


def _posed(local: np.ndarray, world_from_object: np.ndarray) -> np.ndarray:
    return local @ world_from_object[:3, :3].T + world_from_object[:3, 3]


class PosedObjectPoints(Mapping):
    """Observation.ground_truth_object_points: label -> (N, 3) float64 points inside the
    object's true shape at the pose it had when the frame was taken (world frame, metres).
    The poses are taken with the frame; the points are made only when a reference asks for
    them, so agents that never read the truth pay nothing for it."""

    def __init__(self, local_points, poses: dict[int, np.ndarray]):
        self._local_points, self._poses = local_points, poses
        self._points: dict[int, np.ndarray] = {}

    def __getitem__(self, label: int) -> np.ndarray:
        if label not in self._points:
            self._points[label] = _posed(self._local_points(label), self._poses[label])
        return self._points[label]

    def __iter__(self):
        return iter(self._poses)

    def __len__(self) -> int:
        return len(self._poses)


def hidden_share(model: mujoco.MjModel, data: mujoco.MjData, world_from_camera: np.ndarray,
                 K: np.ndarray, size: tuple[int, int],
                 xy_range: tuple[tuple[float, float], tuple[float, float]] = TABLE_CHECK_XY,
                 samples: int = 41) -> float:
    """Share of a samples x samples grid of table-top points (x, y in xy_range, metres) that
    the robot hides from the camera: rays from the camera cast against the robot's geoms
    alone (group 2) stop short of the point. A point outside the image (size: width, height)
    is not counted as hidden: that is the camera's framing, not the robot's doing."""
    (x0, x1), (y0, y1) = xy_range
    xs, ys = np.meshgrid(np.linspace(x0, x1, samples), np.linspace(y0, y1, samples))
    points = np.column_stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)])
    origin = np.ascontiguousarray(world_from_camera[:3, 3], dtype=np.float64)
    vec = points - origin
    dist = np.linalg.norm(vec, axis=1)
    vec /= dist[:, None]
    n = len(points)
    geomid = np.zeros(n, dtype=np.int32)
    hit = np.zeros(n, dtype=np.float64)
    normal = np.zeros(3 * n, dtype=np.float64)
    mujoco.mj_multiRay(model, data, origin, np.ascontiguousarray(vec.ravel()), ROBOT_GROUP, 1,
                       -1, geomid, hit, normal, n, float(dist.max()) + 1.0)
    blocked = (geomid >= 0) & (hit > 0) & (hit < dist - 1e-3)
    camera_from_world = np.linalg.inv(world_from_camera)
    local = points @ camera_from_world[:3, :3].T + camera_from_world[:3, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = local[:, :2] / local[:, 2:3] * np.diag(K)[:2] + K[:2, 2]
    in_view = (local[:, 2] > 0) & np.all((uv >= 0) & (uv < size), axis=1)
    return float(np.count_nonzero(blocked & in_view)) / float(n)


def scene_target_shape(scene: Scene):
    """perception.target_shape.TargetShape of a scene's target, from its shape alone (no
    simulation): what a real robot is told about the object it retrieves."""
    from ..perception.target_shape import TargetShape
    from .builder import object_geometry

    return TargetShape.from_vertices(object_geometry(scene.target).mesh.vertices)


def scene_robot_hidden_share(scene: Scene) -> float:
    """The share of the table x, y in [-0.4, 0.4] that the scene's parked robot hides from
    its camera, from a model of the table and robot alone (no objects, no settling)."""
    robot = scene.robot.build()
    xml, assets = build_mjcf(scene, [], robot)
    model = mujoco.MjModel.from_xml_string(xml, assets)
    data = mujoco.MjData(model)
    for arm in robot.arms:
        for name, q in zip(arm.joint_names, arm.parked_q, strict=True):
            data.qpos[model.jnt_qposadr[model.joint(name).id]] = q
    mujoco.mj_forward(model, data)
    cam = scene.camera
    return hidden_share(model, data, look_at(cam.position, cam.look_at),
                        intrinsics_from_fov(*cam.image_size, cam.fov_y), cam.image_size)


class SimWorld:
    """A scene in MuJoCo with the scene's robot; implements the World interface.

    rng drives the jitter (at construction) and the depth noise (every observation).
    renderer: "auto" (OpenGL, else ray casting), "opengl" or "raycast". physics: "sleep" or
    "awake" (PHYSICS).
    """

    def __init__(self, scene: Scene, rng: np.random.Generator, renderer: str = "auto",
                 depth_noise: str | None = None, timestep: float = 0.002,
                 physics: str = "sleep", stall_guard: bool = True,
                 execution: ExecutionConfig | None = None,
                 simulation: SimulationConfig | None = None):
        """stall_guard: an arm that cannot follow its path (STALL_RAD behind its servo
        targets) stops there and gives up the rest of that segment, as a robot's collision
        detection would stop it; off (before 0.5.0), the servos kept pulling, and when the next
        segment began the pent-up error swung the arm through the clutter.
        execution: how the paths run (robot.model.ExecutionConfig: the arm's speed on
        FREE_SPACE_SEGMENTS, its STALL_CHECKS); its defaults when None. simulation: how
        MuJoCo renders and integrates (world.settings.SimulationConfig: anti-aliasing,
        noslip, the first settle); its defaults when None."""
        if physics not in PHYSICS:
            raise ValueError(f"physics {physics!r}: expected one of {PHYSICS}")
        execution = execution or ExecutionConfig()
        self.execution = execution
        self.simulation = simulation = simulation or SimulationConfig()
        self.scene = scene
        self.physics = physics
        self.stall_guard = stall_guard
        self.stalls: list[str] = []  # the labels of the segments the stall guard cut short
        self._kinematics: dict = {}  # arm name -> robot.kinematics.RobotKinematics, on a stall
        self.rng = rng
        self.robot: RobotModel = scene.robot.build()
        self.objects: list[PlacedObject] = place_objects(scene, rng)
        self._object_local: dict[int, np.ndarray] = {}  # see _local_points
        xml, assets = build_mjcf(scene, self.objects, self.robot, timestep)
        try:
            self.model = mujoco.MjModel.from_xml_string(xml, assets)
        except ValueError as exc:
            raise SceneError([f"{scene.path or scene.name}: MuJoCo rejected the built model "
                              f"({exc})"]) from exc
        m = self.model
        m.vis.quality.offsamples = simulation.render_samples
        m.opt.noslip_iterations = simulation.noslip_iterations
        self.data = mujoco.MjData(m)
        self._arms: dict[str, _ArmIndices] = {}
        for arm in self.robot.arms:
            p = arm.prefix
            fingers = {m.body(f"{p}finger_{side}").id for side in ("left", "right")}
            self._arms[arm.name] = _ArmIndices(
                qadr=np.array([m.jnt_qposadr[m.joint(n).id] for n in arm.joint_names]),
                finger_qadr=np.array([m.jnt_qposadr[m.joint(f"{p}finger_{s}").id]
                                      for s in ("left", "right")]),
                act=np.array([m.actuator(f"{p}act_{i}").id for i in range(1, 8)]),
                finger_act=np.array([m.actuator(f"{p}act_finger_{s}").id
                                     for s in ("left", "right")]),
                finger_geoms=frozenset(g for g in range(m.ngeom) if m.geom_bodyid[g] in fingers))
        self._body_ids = np.array([m.body(o.body_name).id for o in self.objects])
        # geom id -> ground-truth label (0 for table, robot, floor)
        self.geom_labels = np.zeros(m.ngeom + 1, dtype=np.int32)
        for obj, body in zip(self.objects, self._body_ids, strict=True):
            self.geom_labels[:-1][m.geom_bodyid == body] = obj.label
        self._collision_vertices = [np.vstack([p.vertices for p in o.shape.convex_parts])
                                    for o in self.objects]
        cam = scene.camera
        self.width, self.height = cam.image_size
        self.K = intrinsics_from_fov(self.width, self.height, cam.fov_y)
        self.world_from_camera = look_at(cam.position, cam.look_at)
        self.renderer = make_renderer(m, CAMERA_NAME, self.width, self.height, self.K,
                                      self.world_from_camera, renderer)
        noise = cam.depth_noise if depth_noise is None else depth_noise
        self.noise = KinectNoise() if noise == "kinect" else None
        self.sim_time_s = 0.0
        self._reset_arm()
        if physics == "sleep" and simulation.first_settle == "sleep":
            self._enable_sleep()
        try:
            self._settle(SETTLE_MAX_S)
        except SimulationUnstable as exc:
            raise SceneError([f"{scene.path or scene.name}: the scene does not settle ({exc}); "
                              "objects probably overlap too deeply"]) from exc
        self._check_on_table()
        if physics == "sleep":  # after the first settle (the same either way, when awake)
            self._enable_sleep()

    def _enable_sleep(self) -> None:
        self.model.opt.sleep_tolerance = SLEEP_TOLERANCE
        self.model.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_SLEEP)

    # ----------------------------------------------------------------- state
    def joint_positions(self) -> dict[str, np.ndarray]:
        """arm name -> (7,) float64 radians, every arm's current configuration."""
        return {name: self.data.qpos[idx.qadr].copy() for name, idx in self._arms.items()}

    def set_arm(self, arm: str, q: np.ndarray) -> None:
        """Put an arm at q (7,) radians at once and hold it there (tests, setup)."""
        idx = self._arms[arm]
        self.data.qpos[idx.qadr] = q
        self.data.ctrl[idx.act] = q
        mujoco.mj_forward(self.model, self.data)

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
        for arm in self.robot.arms:
            idx = self._arms[arm.name]
            self.data.qpos[idx.qadr] = arm.parked_q
            self.data.ctrl[idx.act] = arm.parked_q
            self.data.qpos[idx.finger_qadr] = arm.max_opening / 2
            self.data.ctrl[idx.finger_act] = arm.max_opening / 2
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
                           joint_positions=self.joint_positions(),
                           ground_truth_labels=labels.astype(np.int32),
                           ground_truth_target_points=self.target_points(),
                           ground_truth_object_points=PosedObjectPoints(
                               self._local_points,
                               {o.label: self.world_from_object(o.label) for o in self.objects}))

    def _local_points(self, label: int) -> np.ndarray:
        """(N, 3) float64 points on a TRUTH_POINT_SPACING grid inside object `label`'s true
        shape, in its own frame; computed once per object (trimesh's contains)."""
        if label not in self._object_local:
            mesh = next(o for o in self.objects if o.label == label).shape.mesh
            self._object_local[label] = points_inside(mesh)
        return self._object_local[label]

    def target_points(self) -> np.ndarray:
        """(N, 3) float64 points inside the target's true shape at its current pose, metres,
        world frame (ground truth: `oracle-target` and tests only)."""
        return _posed(self._local_points(self.target_label),
                      self.world_from_object(self.target_label))

    def set_gripper(self, arm: str, opening: float) -> None:
        idx = self._arms[arm]
        half = float(np.clip(opening / 2, 0.0, self.robot.arm(arm).max_opening / 2))
        self.data.ctrl[idx.finger_act] = half

    def follow(self, arm: str, segment: TrajectorySegment) -> bool:
        """Track a joint path of one arm with its position servos (the other arms hold their
        poses), starting from where its joints are, then hold for segment.hold_s. Returns
        whether the stall guard (STALL_RAD) stopped it short of the path's end."""
        if arm not in self._arms:
            raise ValueError(f"the robot {self.robot.name!r} has no arm {arm!r} (arms: "
                             f"{', '.join(self._arms)})")
        idx = self._arms[arm]
        if segment.gripper_opening is not None:
            self.set_gripper(arm, segment.gripper_opening)
        dt = self.model.opt.timestep
        current = self.data.ctrl[idx.act].copy()
        if self.stall_guard:  # from where the arm is: no lag left over from the last segment
            current = self.data.qpos[idx.qadr].copy()
        run = self.execution
        fraction = (run.free_speed_fraction
                    if segment.label in SEGMENTS_AT_FREE_SPEED[run.fast_segments]
                    else SPEED_FRACTION)
        path = np.asarray(segment.joint_path, dtype=np.float64)
        fractions = np.full(len(path), fraction)
        if run.fast_segments == "clear" and segment.clear_until is not None:
            fractions[:segment.clear_until + 1] = run.free_speed_fraction
        speed_limits = self.robot.arm(arm).speed_limits
        act = idx.act  # a slice when the arm's servos are consecutive actuators (a faster write)
        if np.all(np.diff(act) == 1):
            act = slice(int(act[0]), int(act[-1]) + 1)
        ctrl, model, data = self.data.ctrl, self.model, self.data
        qadr = idx.qadr
        per_segment = run.stall_checks == "segment"
        stalled = False
        steps = 0  # of the whole segment ("segment" checks), or of the waypoint ("waypoint")
        for waypoint, fraction in zip(path, fractions, strict=True):
            limits = speed_limits * fraction
            stall_rad = stall_threshold(fraction) if per_segment else STALL_RAD
            duration = max(float(np.max(np.abs(waypoint - current) / limits)), MIN_SEGMENT_S)
            n = max(1, int(round(duration / dt)))
            # the servo targets of every step at once: current + (waypoint - current) * k / n
            targets = current + (waypoint - current) * (np.arange(1, n + 1) / n)[:, None]
            if not per_segment:
                steps = 0
            for k in range(n):
                ctrl[act] = targets[k]
                mujoco.mj_step(model, data)
                steps += 1
                if steps % STALL_CHECK_STEPS == 0:
                    self._check_stable()
                    lag = np.max(np.abs(data.qpos[qadr] - targets[k]))
                    if self.stall_guard and lag > stall_rad:
                        stalled = True
                        break
            self.sim_time_s += (k + 1) * dt
            if stalled:  # hold where the arm is: nothing pent up for the next segment
                ctrl[act] = data.qpos[qadr]
                self.stalls.append(segment.label)
                break
            current = waypoint
        self._step(max(1, int(round((0.15 + segment.hold_s) / dt))))
        return stalled

    def execute(self, action: Action) -> None:
        """Run every segment of the action on action.arm, then let the scene settle. After a
        segment the stall guard cut short, the rest of the primitive is given up: the hand
        opens where it stopped ("release"), lifts STALL_LIFT straight up from there instead
        of the planned "retreat", and goes home; the other segments are skipped."""
        arm = action.arm or self.robot.arms[0].name
        stalled = False
        for segment in action.segments:
            if stalled:
                if segment.label == "release":
                    segment = TrajectorySegment(self.joint_positions()[arm][None].copy(),
                                                segment.gripper_opening, segment.label,
                                                segment.hold_s)
                elif segment.label == "retreat":
                    segment = self._lift_from_here(arm)
                elif segment.label != "return-home":
                    continue
            stalled = self.follow(arm, segment) or stalled
        self._settle(AFTER_ACTION_SETTLE_S)

    def _lift_from_here(self, arm: str) -> TrajectorySegment:
        """A "retreat" lifting the hand STALL_LIFT metres straight up from where it is now,
        in 3 cm steps (as far as IK reaches)."""
        from ..robot.kinematics import kinematics_for

        if arm not in self._kinematics:
            self._kinematics[arm] = kinematics_for(self.robot.arm(arm))
        kin = self._kinematics[arm]
        q = self.joint_positions()[arm].copy()
        pose = kin.tool_pose(q)
        path = [q]
        for dz in np.arange(0.03, STALL_LIFT + 1e-9, 0.03):
            target = pose.copy()
            target[2, 3] += dz
            result = kin.solve(target, path[-1])
            if not result.ok:
                break
            path.append(result.q)
        return TrajectorySegment(np.array(path), None, "retreat")

    # ---------------------------------------------------------------- status
    def held_labels(self) -> set[int]:
        """Labels of objects touched by both fingers of one hand."""
        touching: dict[tuple[str, int], set[int]] = {}
        for i in range(self.data.ncon):
            c = self.data.contact[i]
            for a, b in ((c.geom1, c.geom2), (c.geom2, c.geom1)):
                label = int(self.geom_labels[b])
                if not label:
                    continue
                for name, idx in self._arms.items():
                    if a in idx.finger_geoms:
                        touching.setdefault((name, label), set()).add(
                            int(self.model.geom_bodyid[a]))
        return {label for (_, label), fingers in touching.items() if len(fingers) >= 2}

    def robot_hidden_share(self, xy_range: tuple[tuple[float, float],
                                                  tuple[float, float]] = TABLE_CHECK_XY,
                           samples: int = 41) -> float:
        """Share of the table area x, y in xy_range that the robot and its frame, as they
        stand now, hide from the head camera (see `hidden_share`)."""
        return hidden_share(self.model, self.data, self.world_from_camera, self.K,
                            (self.width, self.height), xy_range, samples)

    def collision_geoms(self) -> dict[int, list[int]]:
        """Object label -> the ids of its geoms that collide (scene checks and measures)."""
        m = self.model
        out: dict[int, list[int]] = {o.label: [] for o in self.objects}
        for g in range(m.ngeom):
            if m.geom_contype[g] and self.geom_labels[g] > 0:
                out[int(self.geom_labels[g])].append(g)
        return out

    def footprints(self) -> list[tuple[PlacedObject, np.ndarray]]:
        """Each object with its footprint now: the (K, 2) counter-clockwise convex hull of its
        collision shape seen from above, metres, world frame (evaluation and scene checks)."""
        from scipy.spatial import ConvexHull

        out = []
        for obj, body, verts in zip(self.objects, self._body_ids, self._collision_vertices,
                                    strict=True):
            rot = self.data.xmat[body].reshape(3, 3)
            xy = (verts @ rot.T + self.data.xpos[body])[:, :2]
            out.append((obj, xy[ConvexHull(xy).vertices]))
        return out

    def target_shape(self):
        """perception.target_shape.TargetShape of the target as the scene file describes it
        (what a real robot is told about its target, not where it is)."""
        from ..perception.target_shape import TargetShape

        target = next(o for o in self.objects if o.spec.is_target)
        return TargetShape.from_vertices(target.shape.mesh.vertices)

    def target_state(self) -> ObjectState:
        return next(s for s in self.object_states() if s.is_target)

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

    def __enter__(self) -> SimWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class SimReferee:
    """Success and failure of an episode in simulation, from the simulator's truth.

    Success: the target is held by both fingers of one hand with its lowest point at least
    lift_height metres above the table. Failure: its reference point leaves the workspace
    (x, y) or it falls below the table top.
    """

    def __init__(self, world: SimWorld, lift_height: float = 0.10):
        self.world = world
        self.lift_height = lift_height

    def target_lifted(self) -> bool:
        target = self.world.target_state()
        return (target.bottom_z >= self.lift_height
                and self.world.target_label in self.world.held_labels())

    def aimed_at_target(self, point: np.ndarray) -> bool:
        """Evaluation only: is the object whose footprint (SimWorld.footprints) lies nearest
        `point` (3,) metres, world frame, the target?"""
        best, best_d = None, np.inf
        for obj, hull in self.world.footprints():
            edges = hull - np.roll(hull, -1, axis=0)  # counter-clockwise: outward normals
            normals = np.column_stack([-edges[:, 1], edges[:, 0]])
            normals /= np.linalg.norm(normals, axis=1, keepdims=True)
            d = max(0.0, float(np.max(np.sum((point[:2] - hull) * normals, axis=1))))
            if d < best_d:
                best, best_d = obj, d
        return best is not None and best.spec.is_target

    def target_in_workspace(self) -> bool:
        target = self.world.target_state()
        x, y, _ = target.position
        return self.world.scene.workspace.contains_xy(x, y) and target.bottom_z > -0.02
