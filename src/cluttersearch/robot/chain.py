"""A serial arm as plain arrays, and numba kernels for its forward kinematics and IK; the
whole robot's bodies as a tree (`BodyTree`, `tree_fk`) for its collision spheres.

`Chain.from_arm` builds the fixed transforms and hinge axes between an arm's base and its
tool centre point from the arm's own data, without MuJoCo (`RobotKinematics` uses it);
`Chain.from_model` reads the same from a compiled MuJoCo model, bit for bit (the test of
the one against the other); `ik_solve` is the
same damped-least-squares iteration as `RobotKinematics.solve_reference` (MuJoCo's
mj_kinematics and mj_jacSite each iteration), compiled: the planner solves IK along every
candidate's path, and with MuJoCo called from Python each of the ~65 iterations of a solve
cost about 0.1 ms of interpreter overhead (benchmarks/profile_episode.py: IK was 56 % of
planning). Written here, not taken from a library, because the iteration must match the
MuJoCo reference kept in the tests (tests/robot/test_chain.py), which it does to rounding.
The body tree places the robot's collision spheres (robot/collision.py), several thousand
times in one episode's planning: MuJoCo's mj_kinematics called from Python cost about 77 µs
a placement, the compiled tree 20-25 µs, the same spheres to rounding (the same test file).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numba
import numpy as np

from . import iiwa7

if TYPE_CHECKING:
    import mujoco

    from .model import ArmSpec


def _quat_to_mat(quat: np.ndarray) -> np.ndarray:
    import mujoco

    out = np.zeros(9)
    mujoco.mju_quat2Mat(out, np.asarray(quat, np.float64))
    return out.reshape(3, 3)


@dataclass(frozen=True)
class Chain:
    """base_pos (3,), base_rot (3, 3): world_from_first-joint-body before its joint;
    link_pos (n, 3), link_rot (n, 3, 3): the fixed transform from joint i-1's body (after its
    rotation) to joint i's body (link 0: identity); axis, anchor (n, 3): each hinge's axis and
    position in its body's frame; tip_pos (3,), tip_rot (3, 3): body of the last joint ->
    tool centre point. Metres, radians."""

    base_pos: np.ndarray
    base_rot: np.ndarray
    link_pos: np.ndarray
    link_rot: np.ndarray
    axis: np.ndarray
    anchor: np.ndarray
    tip_pos: np.ndarray
    tip_rot: np.ndarray

    @classmethod
    def from_arm(cls, arm: ArmSpec) -> Chain:
        """From the arm's own data (robot/iiwa7.py's link table and its mount), without
        MuJoCo: equal to `from_model` on the arm's compiled MJCF (tests/robot/test_chain.py)."""
        return cls(**iiwa7.chain_data(arm.mount_position, arm.mount_quaternion))

    @classmethod
    def from_model(cls, model: mujoco.MjModel, site: int, joints: list[int]) -> Chain:
        """From a MuJoCo model: the chain from the world to `site` through the hinge `joints`
        (ids, base to tip), every other body on the way fixed."""
        import mujoco

        bodies = []
        b = int(model.site_bodyid[site])
        while b != 0:
            bodies.append(b)
            b = int(model.body_parentid[b])
        bodies.reverse()
        joint_body = {int(model.jnt_bodyid[j]): j for j in joints}
        if len(joint_body) != len(joints) or any(model.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE
                                                 for j in joints):
            raise ValueError("a Chain needs one hinge joint per moving body")
        pos, rot = np.zeros(3), np.eye(3)
        base = None
        links_p, links_r, axes, anchors = [], [], [], []
        for body in bodies:
            p, r = model.body_pos[body], _quat_to_mat(model.body_quat[body])
            pos, rot = pos + rot @ p, rot @ r
            if body in joint_body:
                j = joint_body[body]
                if base is None:
                    base = (pos.copy(), rot.copy())
                    links_p.append(np.zeros(3))
                    links_r.append(np.eye(3))
                else:
                    links_p.append(pos.copy())
                    links_r.append(rot.copy())
                axes.append(np.array(model.jnt_axis[j], np.float64))
                anchors.append(np.array(model.jnt_pos[j], np.float64))
                pos, rot = np.zeros(3), np.eye(3)
        if base is None:
            raise ValueError("the site's chain holds none of the joints")
        tip_p = pos + rot @ model.site_pos[site]
        tip_r = rot @ _quat_to_mat(model.site_quat[site])
        return cls(base[0], base[1], np.array(links_p), np.array(links_r), np.array(axes),
                   np.array(anchors), tip_p, tip_r)


@numba.njit(cache=True, inline="always")
def _mv(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(3, 3) @ (3,), unrolled (numba's @ calls BLAS, slow for 3 x 3)."""
    out = np.empty(3)
    for i in range(3):
        out[i] = m[i, 0] * v[0] + m[i, 1] * v[1] + m[i, 2] * v[2]
    return out


@numba.njit(cache=True, inline="always")
def _mm(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(3, 3) @ (3, 3), unrolled."""
    out = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            out[i, j] = a[i, 0] * b[0, j] + a[i, 1] * b[1, j] + a[i, 2] * b[2, j]
    return out


@numba.njit(cache=True)
def _axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """(3, 3) rotation by angle about the unit axis (3,)."""
    x, y, z = axis[0], axis[1], axis[2]
    c, s = np.cos(angle), np.sin(angle)
    t = 1.0 - c
    out = np.empty((3, 3))
    out[0, 0] = t * x * x + c
    out[0, 1] = t * x * y - s * z
    out[0, 2] = t * x * z + s * y
    out[1, 0] = t * x * y + s * z
    out[1, 1] = t * y * y + c
    out[1, 2] = t * y * z - s * x
    out[2, 0] = t * x * z - s * y
    out[2, 1] = t * y * z + s * x
    out[2, 2] = t * z * z + c
    return out


@numba.njit(cache=True)
def chain_fk(q, base_pos, base_rot, link_pos, link_rot, axis, anchor, tip_pos, tip_rot):
    """Tool pose and the hinges in the world at q (n,): (tool position (3,), tool rotation
    (3, 3), hinge anchors (n, 3), hinge axes (n, 3)), metres."""
    n = q.shape[0]
    pos = base_pos.copy()
    rot = base_rot.copy()
    anchors = np.empty((n, 3))
    axes = np.empty((n, 3))
    for i in range(n):
        if i > 0:
            pos = pos + _mv(rot, link_pos[i])
            rot = _mm(rot, link_rot[i])
        anchors[i] = pos + _mv(rot, anchor[i])
        axes[i] = _mv(rot, axis[i])
        turn = _axis_rotation(axis[i], q[i])
        pos = pos + _mv(rot, anchor[i] - _mv(turn, anchor[i]))
        rot = _mm(rot, turn)
    return pos + _mv(rot, tip_pos), _mm(rot, tip_rot), anchors, axes


@numba.njit(cache=True)
def rotation_error(current: np.ndarray, target: np.ndarray) -> np.ndarray:
    """(3,) axis-angle error, world frame, rotating current onto target (both (3, 3)), as
    kinematics._rotation_error (quaternion of target current^T, shortest way round)."""
    d = _mm(target, current.T.copy())
    tr = d[0, 0] + d[1, 1] + d[2, 2]
    if tr > 0.0:  # Shepperd's method, as mju_mat2Quat
        s = np.sqrt(tr + 1.0) * 2.0
        w, x = 0.25 * s, (d[2, 1] - d[1, 2]) / s
        y, z = (d[0, 2] - d[2, 0]) / s, (d[1, 0] - d[0, 1]) / s
    elif d[0, 0] > d[1, 1] and d[0, 0] > d[2, 2]:
        s = np.sqrt(1.0 + d[0, 0] - d[1, 1] - d[2, 2]) * 2.0
        w, x = (d[2, 1] - d[1, 2]) / s, 0.25 * s
        y, z = (d[0, 1] + d[1, 0]) / s, (d[0, 2] + d[2, 0]) / s
    elif d[1, 1] > d[2, 2]:
        s = np.sqrt(1.0 + d[1, 1] - d[0, 0] - d[2, 2]) * 2.0
        w, x = (d[0, 2] - d[2, 0]) / s, (d[0, 1] + d[1, 0]) / s
        y, z = 0.25 * s, (d[1, 2] + d[2, 1]) / s
    else:
        s = np.sqrt(1.0 + d[2, 2] - d[0, 0] - d[1, 1]) * 2.0
        w, x = (d[1, 0] - d[0, 1]) / s, (d[0, 2] + d[2, 0]) / s
        y, z = (d[1, 2] + d[2, 1]) / s, 0.25 * s
    norm = np.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / norm, x / norm, y / norm, z / norm
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    out = np.zeros(3)
    angle = 2.0 * np.arccos(min(max(w, -1.0), 1.0))
    sin_half = np.sqrt(max(1.0 - w * w, 0.0))
    if sin_half < 1e-9:
        return out
    out[0], out[1], out[2] = x / sin_half * angle, y / sin_half * angle, z / sin_half * angle
    return out


@numba.njit(cache=True)
def _dls_step(J: np.ndarray, e: np.ndarray, lam2: float) -> np.ndarray:
    """J^T (J J^T + lam2 I)^-1 e for J (6, n), by a Cholesky factorisation of the 6 x 6."""
    m, n = J.shape
    A = np.empty((m, m))
    for i in range(m):
        for j in range(i + 1):
            acc = 0.0
            for k in range(n):
                acc += J[i, k] * J[j, k]
            A[i, j] = acc
    for i in range(m):
        A[i, i] += lam2
    L = np.zeros((m, m))
    for i in range(m):
        for j in range(i + 1):
            acc = A[i, j]
            for k in range(j):
                acc -= L[i, k] * L[j, k]
            L[i, j] = np.sqrt(acc) if i == j else acc / L[j, j]
    y = np.empty(m)
    for i in range(m):
        acc = e[i]
        for k in range(i):
            acc -= L[i, k] * y[k]
        y[i] = acc / L[i, i]
    x = np.empty(m)
    for i in range(m - 1, -1, -1):
        acc = y[i]
        for k in range(i + 1, m):
            acc -= L[k, i] * x[k]
        x[i] = acc / L[i, i]
    dq = np.zeros(n)
    for k in range(n):
        for i in range(m):
            dq[k] += J[i, k] * x[i]
    return dq


@numba.njit(cache=True)
def ik_solve(target, seed, lower, upper, base_pos, base_rot, link_pos, link_rot, axis, anchor,
             tip_pos, tip_rot, max_iterations, position_tolerance, rotation_tolerance,
             damping, max_step):
    """Damped least squares toward a (4, 4) world_from_tool target from seed (n,), clipped to
    [lower, upper] each step: (q (n,), converged, position error m, rotation error rad)."""
    n = seed.shape[0]
    q = np.minimum(np.maximum(seed.astype(np.float64), lower), upper)
    pos_err = np.inf
    rot_err = np.inf
    J = np.empty((6, n))
    e = np.empty(6)
    target_rot = np.ascontiguousarray(target[:3, :3])
    target_pos = target[:3, 3].copy()
    for _ in range(max_iterations):
        p, r, anchors, axes = chain_fk(q, base_pos, base_rot, link_pos, link_rot, axis, anchor,
                                       tip_pos, tip_rot)
        e_p = target_pos - p
        e_r = rotation_error(r, target_rot)
        pos_err = np.sqrt(np.sum(e_p * e_p))
        rot_err = np.sqrt(np.sum(e_r * e_r))
        if pos_err < position_tolerance and rot_err < rotation_tolerance:
            return q, True, pos_err, rot_err
        for i in range(n):
            a = axes[i]
            v = p - anchors[i]
            J[0, i] = a[1] * v[2] - a[2] * v[1]
            J[1, i] = a[2] * v[0] - a[0] * v[2]
            J[2, i] = a[0] * v[1] - a[1] * v[0]
            J[3, i], J[4, i], J[5, i] = a[0], a[1], a[2]
        e[:3] = e_p
        e[3:] = 0.5 * e_r
        dq = _dls_step(J, e, damping * damping)
        norm = np.sqrt(np.sum(dq * dq))
        if norm > max_step:
            dq *= max_step / norm
        q = np.minimum(np.maximum(q + dq, lower), upper)
    return q, False, pos_err, rot_err


JOINT_FIXED, JOINT_HINGE, JOINT_SLIDE = 0, 1, 2


@dataclass(frozen=True)
class BodyTree:
    """A robot's bodies as plain arrays, for the forward kinematics of every body at once
    (the collision spheres): parent (B,) int64, the index of each body's parent in this
    tree; body_pos (B, 3), body_rot (B, 3, 3):
    each body's fixed offset from its parent; kind (B,) int64: its joint (JOINT_FIXED,
    JOINT_HINGE, JOINT_SLIDE; one at most); axis, anchor (B, 3): the joint's axis and
    position in the body's frame; coordinate (B,) int64: the joint's index in the
    configuration vector `tree_fk` takes (-1: none). Bodies come parents first; a body
    whose parent is the world has parent -1 and its offset from the world frame. Metres,
    radians."""

    parent: np.ndarray
    body_pos: np.ndarray
    body_rot: np.ndarray
    kind: np.ndarray
    axis: np.ndarray
    anchor: np.ndarray
    coordinate: np.ndarray

    @classmethod
    def from_model(cls, model: mujoco.MjModel, bodies: list[int], joints: list[int]
                   ) -> BodyTree:
        """From a MuJoCo model: the trees under the world that hold `bodies` (ids), every
        body on the way included; `joints` (ids) give the configuration vector's order. A
        body's joint must be a hinge or a slide, and only listed joints may move."""
        import mujoco

        keep: set[int] = set()
        for b in bodies:
            while b != 0:
                keep.add(int(b))
                b = int(model.body_parentid[b])
        order = sorted(keep)  # MuJoCo numbers parents before their children
        index = {b: i for i, b in enumerate(order)}
        coordinate = {int(j): k for k, j in enumerate(joints)}
        kinds = {int(mujoco.mjtJoint.mjJNT_HINGE): JOINT_HINGE,
                 int(mujoco.mjtJoint.mjJNT_SLIDE): JOINT_SLIDE}
        n = len(order)
        out = dict(parent=np.full(n, -1, np.int64), body_pos=np.zeros((n, 3)),
                   body_rot=np.zeros((n, 3, 3)), kind=np.zeros(n, np.int64),
                   axis=np.zeros((n, 3)), anchor=np.zeros((n, 3)),
                   coordinate=np.full(n, -1, np.int64))
        for i, b in enumerate(order):
            parent = int(model.body_parentid[b])
            out["parent"][i] = index.get(parent, -1)
            out["body_pos"][i] = model.body_pos[b]
            out["body_rot"][i] = _quat_to_mat(model.body_quat[b])
            count = int(model.body_jntnum[b])
            if count > 1:
                raise ValueError(f"body {model.body(b).name!r} has {count} joints")
            if count == 1:
                j = int(model.body_jntadr[b])
                if int(model.jnt_type[j]) not in kinds or j not in coordinate:
                    raise ValueError(f"joint {model.joint(j).name!r} is not a listed hinge "
                                     "or slide")
                out["kind"][i] = kinds[int(model.jnt_type[j])]
                out["axis"][i] = model.jnt_axis[j]
                out["anchor"][i] = model.jnt_pos[j]
                out["coordinate"][i] = coordinate[j]
        return cls(**out)

    @classmethod
    def from_bodies(cls, bodies: list[dict], joints: list[str]) -> BodyTree:
        """From a body list as robot/iiwa7.py's `body_data` gives it (parents first), without
        MuJoCo: every body; `joints` (names) give the configuration vector's order. A moving
        body's joint must be listed."""
        kinds = {"fixed": JOINT_FIXED, "hinge": JOINT_HINGE, "slide": JOINT_SLIDE}
        coordinate = {name: k for k, name in enumerate(joints)}
        for body in bodies:
            if body["joint"] != "fixed" and body["joint_name"] not in coordinate:
                raise ValueError(f"joint {body['joint_name']!r} is not a listed hinge or slide")
        return cls(parent=np.array([b["parent"] for b in bodies], np.int64),
                   body_pos=np.array([b["pos"] for b in bodies], np.float64),
                   body_rot=np.array([b["rot"] for b in bodies], np.float64),
                   kind=np.array([kinds[b["joint"]] for b in bodies], np.int64),
                   axis=np.array([b["axis"] for b in bodies], np.float64),
                   anchor=np.zeros((len(bodies), 3)),
                   coordinate=np.array([coordinate.get(b["joint_name"], -1)
                                        if b["joint"] != "fixed" else -1 for b in bodies],
                                       np.int64))

    def kernel_args(self) -> tuple[np.ndarray, ...]:
        """The arrays `tree_fk` and `tree_spheres` take after q, in their order."""
        return (self.parent, self.body_pos, self.body_rot, self.kind, self.axis, self.anchor,
                self.coordinate)


@numba.njit(cache=True)
def tree_fk(q, parent, body_pos, body_rot, kind, axis, anchor, coordinate):
    """Every body's world pose at configuration q (K,): (positions (B, 3), rotations
    (B, 3, 3)), metres; a body whose parent is -1 hangs from the world frame."""
    n = parent.shape[0]
    pos = np.empty((n, 3))
    rot = np.empty((n, 3, 3))
    for i in range(n):
        p = parent[i]
        if p < 0:
            pos[i] = body_pos[i]
            rot[i] = body_rot[i]
        else:
            pos[i] = pos[p] + _mv(rot[p], body_pos[i])
            rot[i] = _mm(rot[p], body_rot[i])
        if kind[i] == JOINT_HINGE:
            turn = _axis_rotation(axis[i], q[coordinate[i]])
            pos[i] = pos[i] + _mv(rot[i], anchor[i] - _mv(turn, anchor[i]))
            rot[i] = _mm(rot[i], turn)
        elif kind[i] == JOINT_SLIDE:
            pos[i] = pos[i] + _mv(rot[i], axis[i]) * q[coordinate[i]]
    return pos, rot


@numba.njit(cache=True)
def tree_spheres(q, parent, body_pos, body_rot, kind, axis, anchor, coordinate, sphere_body,
                 sphere_local):
    """(P, 4) world spheres fixed in the tree's bodies: sphere_body (P,) int64, sphere_local
    (P, 4) centre (metres, in that body's frame) and radius."""
    pos, rot = tree_fk(q, parent, body_pos, body_rot, kind, axis, anchor, coordinate)
    out = np.empty((sphere_body.shape[0], 4))
    for k in range(sphere_body.shape[0]):
        b = sphere_body[k]
        r = rot[b]
        c = sphere_local[k]
        for i in range(3):
            out[k, i] = pos[b, i] + r[i, 0] * c[0] + r[i, 1] * c[1] + r[i, 2] * c[2]
        out[k, 3] = c[3]
    return out
