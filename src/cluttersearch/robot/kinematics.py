"""Forward and inverse kinematics of one arm (no scene objects), from the arm's own data.

Forward kinematics runs on the arm's chain (robot/chain.py, compiled); the arm's MuJoCo model
is the references' backend, built only when a reference is used. Inverse kinematics is
damped least squares on the site Jacobian of the tool centre point,
projected onto the joint limits: `solve` runs it compiled on the arm's chain (robot/chain.py),
`solve_reference` the same iteration on MuJoCo's mj_kinematics and mj_jacSite (the tests hold
them to each other). Poses are 4x4 world_from_tool matrices (metres); the tool
frame has z along the fingers and y along the closing direction.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .chain import Chain, chain_fk, ik_solve
from .model import ArmSpec

IK_POSITION_TOLERANCE = 0.003  # metres
IK_ROTATION_TOLERANCE = 0.03  # radians
IK_MAX_ITERATIONS = 120
IK_DAMPING = 0.03
IK_MAX_STEP = 0.4  # radians, the longest joint step of one iteration
MAX_WAYPOINT_JUMP = 0.6  # radians in any joint between consecutive Cartesian waypoints


def _rotation_error(current: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(3,) axis-angle error, world frame, rotating `current` onto `target` (both (3, 3))."""
    import mujoco

    delta = target @ current.T
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, delta.ravel())
    if quat[0] < 0:
        quat = -quat
    angle = 2.0 * np.arccos(np.clip(quat[0], -1.0, 1.0))
    sin_half = np.sqrt(max(1.0 - quat[0] ** 2, 0.0))
    if sin_half < 1e-9:
        return np.zeros(3)
    return quat[1:] / sin_half * angle


@dataclass
class IKResult:
    q: np.ndarray | None
    position_error: float
    rotation_error: float
    reason: str = ""

    @property
    def ok(self) -> bool:
        return self.q is not None


class RobotKinematics:
    """One arm's kinematic model at its mount (table frame, metres), without the scene: plain
    numpy and compiled kernels on the arm's own data (robot.chain.Chain.from_arm); MuJoCo's
    model of the arm (`model`, `data`, `set`, the *_reference methods) is built only when
    one of those is first used."""

    def __init__(self, arm: ArmSpec):
        self.arm = arm
        self.lower = arm.lower
        self.upper = arm.upper
        self.chain = Chain.from_arm(arm)

    @cached_property
    def _mujoco_model(self) -> tuple:
        """(mujoco, model, data, tcp site id, qpos addresses (7,), dof addresses (7,), finger
        qpos addresses (2,)): the arm's MJCF compiled, the first time a reference needs it."""
        import mujoco  # the reference backend: imported when first used

        model = mujoco.MjModel.from_xml_string(self.arm.kinematics_xml())
        joints = [model.joint(n).id for n in self.arm.joint_names]
        fingers = [model.joint(f"{self.arm.prefix}finger_{side}").id
                   for side in ("left", "right")]
        return (mujoco, model, mujoco.MjData(model), model.site(f"{self.arm.prefix}tcp").id,
                model.jnt_qposadr[joints], model.jnt_dofadr[joints], model.jnt_qposadr[fingers])

    @property
    def model(self):
        """The arm's compiled MuJoCo model (mujoco.MjModel; the references' backend)."""
        return self._mujoco_model[1]

    @property
    def data(self):
        """Its mujoco.MjData, at the configuration `set` last put it in."""
        return self._mujoco_model[2]

    def set(self, q: np.ndarray, finger_opening: float = 0.0) -> None:
        """Put MuJoCo's model at configuration q (7,) radians with the fingers
        `finger_opening` metres apart (default closed) and update poses."""
        mujoco, model, data, _, qadr, _, finger_qadr = self._mujoco_model
        data.qpos[:] = 0
        data.qpos[qadr] = q
        data.qpos[finger_qadr] = finger_opening / 2
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)

    def tool_pose(self, q: np.ndarray) -> np.ndarray:
        """(4, 4) world_from_tool at configuration q (7,) radians (the compiled chain;
        `tool_pose_reference` is MuJoCo's, equal to rounding)."""
        c = self.chain
        pos, rot, _, _ = chain_fk(np.asarray(q, np.float64), c.base_pos, c.base_rot,
                                  c.link_pos, c.link_rot, c.axis, c.anchor, c.tip_pos,
                                  c.tip_rot)
        pose = np.eye(4)
        pose[:3, :3] = rot
        pose[:3, 3] = pos
        return pose

    def tool_pose_reference(self, q: np.ndarray) -> np.ndarray:
        """`tool_pose` from MuJoCo's mj_kinematics."""
        self.set(q)
        tcp = self._mujoco_model[3]
        pose = np.eye(4)
        pose[:3, :3] = self.data.site_xmat[tcp].reshape(3, 3)
        pose[:3, 3] = self.data.site_xpos[tcp]
        return pose

    def solve(self, target: np.ndarray, seed: np.ndarray) -> IKResult:
        """IK for a (4, 4) world_from_tool target from seed (7,); None with a reason if the pose
        cannot be reached within the joint limits (compiled; see solve_reference)."""
        c = self.chain
        q, ok, pos_err, rot_err = ik_solve(
            np.ascontiguousarray(target, np.float64), np.asarray(seed, np.float64),
            self.lower, self.upper, c.base_pos, c.base_rot, c.link_pos, c.link_rot, c.axis,
            c.anchor, c.tip_pos, c.tip_rot, IK_MAX_ITERATIONS, IK_POSITION_TOLERANCE,
            IK_ROTATION_TOLERANCE, IK_DAMPING, IK_MAX_STEP)
        if ok:
            return IKResult(q, float(pos_err), float(rot_err))
        return IKResult(None, float(pos_err), float(rot_err),
                        f"IK did not converge (position error {pos_err * 100:.1f} cm, rotation "
                        f"error {np.rad2deg(rot_err):.0f} deg): pose unreachable")

    def solve_reference(self, target: np.ndarray, seed: np.ndarray) -> IKResult:
        """`solve` on MuJoCo's kinematics and Jacobian, iterated in Python (the reference)."""
        mujoco, model, data, tcp, _, dof, _ = self._mujoco_model
        jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
        q = np.clip(np.asarray(seed, dtype=np.float64), self.lower, self.upper)
        pos_err = rot_err = np.inf
        for _ in range(IK_MAX_ITERATIONS):
            self.set(q)
            current_p = data.site_xpos[tcp]
            current_r = data.site_xmat[tcp].reshape(3, 3)
            e_p = target[:3, 3] - current_p
            e_r = _rotation_error(current_r, target[:3, :3])
            pos_err, rot_err = float(np.linalg.norm(e_p)), float(np.linalg.norm(e_r))
            if pos_err < IK_POSITION_TOLERANCE and rot_err < IK_ROTATION_TOLERANCE:
                return IKResult(q, pos_err, rot_err)
            mujoco.mj_jacSite(model, data, jacp, jacr, tcp)
            J = np.vstack([jacp[:, dof], jacr[:, dof]])
            e = np.concatenate([e_p, 0.5 * e_r])
            JJt = J @ J.T + (IK_DAMPING**2) * np.eye(6)
            dq = J.T @ np.linalg.solve(JJt, e)
            norm = np.linalg.norm(dq)
            if norm > IK_MAX_STEP:
                dq *= IK_MAX_STEP / norm
            q = np.clip(q + dq, self.lower, self.upper)
        return IKResult(None, pos_err, rot_err,
                        f"IK did not converge (position error {pos_err * 100:.1f} cm, rotation "
                        f"error {np.rad2deg(rot_err):.0f} deg): pose unreachable")

    def solve_path(self, poses: list[np.ndarray], seed: np.ndarray
                   ) -> tuple[np.ndarray | None, str]:
        """IK along a Cartesian path, each waypoint seeded by the previous solution.

        -> ((N, 7) joint path, "") or (None, reason) when a waypoint is unreachable or the
        solution jumps by more than MAX_WAYPOINT_JUMP between waypoints."""
        path = []
        q = seed
        for index, pose in enumerate(poses):
            result = self.solve(pose, q)
            if not result.ok:
                return None, f"waypoint {index}: {result.reason}"
            if path and np.max(np.abs(result.q - path[-1])) > MAX_WAYPOINT_JUMP:
                return None, f"waypoint {index}: joint jump (IK branch switch)"
            path.append(result.q)
            q = result.q
        return np.array(path), ""


KINEMATICS_MEMO_SIZE = 16  # arms whose kinematic models are kept per process
_kinematics_memo: dict[str, RobotKinematics] = {}


def kinematics_for(arm: ArmSpec) -> RobotKinematics:
    """The arm's RobotKinematics, built once per process and arm model (keyed by the arm's
    kinematic MJCF, which holds its mount): the planner's reach, the agent, the segmenter's
    robot mask, the simulator's stall recovery and the recordings share one. Every call
    sets the configuration it reads, so sharing is safe within a thread."""
    key = arm.kinematics_xml()
    if key not in _kinematics_memo:
        if len(_kinematics_memo) >= KINEMATICS_MEMO_SIZE:
            _kinematics_memo.pop(next(iter(_kinematics_memo)))
        _kinematics_memo[key] = RobotKinematics(arm)
    return _kinematics_memo[key]
