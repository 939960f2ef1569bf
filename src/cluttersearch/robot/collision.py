"""The robot approximated by spheres, and sphere-versus-voxel collision checks.

Spheres are placed along every capsule of the arm and over the hand and fingers, from the
robot's own model (no scene ground truth). Obstacles are a uint8 voxel grid (1 = occupied).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numba
import numpy as np

from . import iiwa7
from .chain import BodyTree, tree_spheres

if TYPE_CHECKING:
    from .kinematics import RobotKinematics


def _local_spheres(kind: str, size: np.ndarray) -> np.ndarray:
    """(S, 4) sphere centres (geom frame) and radii covering one geom: kind "capsule",
    "cylinder" or "box", size (3,) MuJoCo's half sizes (metres)."""
    if kind == "capsule":
        radius, half = size[0], size[1]
        n = max(2, int(np.ceil(2 * half / radius)) + 1)
        z = np.linspace(-half, half, n)
        return np.column_stack([np.zeros(n), np.zeros(n), z, np.full(n, radius)])
    if kind == "cylinder":
        radius, half = size[0], size[1]
        n = max(2, int(np.ceil(2 * half / radius)) + 1)
        z = np.linspace(-half, half, n)
        return np.column_stack([np.zeros(n), np.zeros(n), z, np.full(n, radius * 1.1)])
    if kind == "box":
        r = float(min(size)) * 1.2
        axes = [np.linspace(-s + min(s, r * 0.8), s - min(s, r * 0.8), max(1, int(np.ceil(
            2 * s / (1.4 * r))))) for s in size]
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
        return np.column_stack([grid, np.full(len(grid), r)])
    raise ValueError(f"no spheres for a {kind!r} geom")


HAND_BODIES = ("hand", "finger_left", "finger_right")  # names without the arm's prefix


class RobotSpheres:
    """Spheres covering the robot at a configuration, world frame."""

    def __init__(self, kinematics: RobotKinematics, skip_bodies: tuple[str, ...] = (
            "iiwa_base", "iiwa_link_1")):
        """skip_bodies: bodies (names without the arm's prefix) left out: the base and the
        first link never move off the mount, which is known not to collide. Built from the
        arm's own data (iiwa7.body_data, no MuJoCo); `kinematics` serves `at_reference`."""
        self.kin = kinematics
        arm = kinematics.arm
        bodies = iiwa7.body_data(arm.mount_position, arm.mount_quaternion)
        self.tree = BodyTree.from_bodies(bodies, [*iiwa7.JOINT_NAMES, "finger_left",
                                                  "finger_right"])
        local, point_body, hand, self._geoms_of = [], [], [], []  # (body, geom k, local)
        for b, body in enumerate(bodies):
            if body["name"] in skip_bodies:
                continue
            for k, (kind, size, pos, rot) in enumerate(body["geoms"]):
                spheres = _local_spheres(kind, size)
                centres = pos + np.einsum("ij,nj->ni", rot, spheres[:, :3])  # body frame
                local.append(np.column_stack([centres, spheres[:, 3]]))
                point_body.append(np.full(len(spheres), b, np.int64))
                hand.append(np.full(len(spheres), body["name"] in HAND_BODIES))
                self._geoms_of.append((body["name"], k, spheres))
        self._body_spheres = np.vstack(local)
        self._point_body = np.concatenate(point_body)
        self.is_hand = np.concatenate(hand)
        self._args = self.tree.kernel_args()
        self._config = np.zeros(len(arm.joint_names) + 2)  # q, then each finger's slide

    def at(self, q: np.ndarray, finger_opening: float = 0.0) -> np.ndarray:
        """(S, 4) float64 world sphere centres (metres) and radii at configuration q (7,),
        fingers `finger_opening` metres apart (default closed): compiled forward kinematics
        of the robot's bodies (chain.tree_spheres; `at_reference` is MuJoCo's)."""
        config = self._config
        config[:-2] = q
        config[-2:] = finger_opening / 2
        return tree_spheres(config, *self._args, self._point_body, self._body_spheres)

    def at_reference(self, q: np.ndarray, finger_opening: float = 0.0) -> np.ndarray:
        """`at` from MuJoCo's mj_kinematics on the arm's compiled MJCF (the reference)."""
        model = self.kin.model
        geoms = np.concatenate([
            np.full(len(local), model.body(self.kin.arm.prefix + name).geomadr[0] + k)
            for name, k, local in self._geoms_of])
        local = np.vstack([local for *_, local in self._geoms_of])  # (S, 4), geom frames
        self.kin.set(q, finger_opening)
        d = self.kin.data
        pos, rot = d.geom_xpos[geoms], d.geom_xmat[geoms].reshape(-1, 3, 3)
        centres = pos + np.einsum("nij,nj->ni", rot, local[:, :3])
        return np.column_stack([centres, local[:, 3]])


@numba.njit(cache=True, inline="always")
def _voxel_box(cx, cy, cz, r, shape, grid_origin, res):
    """(i0, i1, j0, j1, k0, k1): the voxel indices, clipped to the grid, that the sphere's
    bounding box touches (empty when i0 > i1, j0 > j1 or k0 > k1)."""
    i0 = max(int(np.floor((cx - r - grid_origin[0]) / res)), 0)
    i1 = min(int(np.floor((cx + r - grid_origin[0]) / res)), shape[0] - 1)
    j0 = max(int(np.floor((cy - r - grid_origin[1]) / res)), 0)
    j1 = min(int(np.floor((cy + r - grid_origin[1]) / res)), shape[1] - 1)
    k0 = max(int(np.floor((cz - r - grid_origin[2]) / res)), 0)
    k1 = min(int(np.floor((cz + r - grid_origin[2]) / res)), shape[2] - 1)
    return i0, i1, j0, j1, k0, k1


@numba.njit(cache=True)
def _sphere_hits_voxels(cx, cy, cz, r, obstacles, grid_origin, res):
    """True where the sphere (centre, radius, metres) overlaps the box of an obstacle voxel."""
    i0, i1, j0, j1, k0, k1 = _voxel_box(cx, cy, cz, r, obstacles.shape, grid_origin, res)
    for i in range(i0, i1 + 1):
        bx0 = grid_origin[0] + i * res
        dx = max(bx0 - cx, 0.0, cx - (bx0 + res))
        for j in range(j0, j1 + 1):
            by0 = grid_origin[1] + j * res
            dy = max(by0 - cy, 0.0, cy - (by0 + res))
            for k in range(k0, k1 + 1):
                if obstacles[i, j, k] == 0:
                    continue
                bz0 = grid_origin[2] + k * res
                dz = max(bz0 - cz, 0.0, cz - (bz0 + res))
                if dx * dx + dy * dy + dz * dz < r * r:
                    return True
    return False


@numba.njit(cache=True)
def occupancy_sums(obstacles):
    """(nx+1, ny+1, nz+1) int32 summed-volume table of a uint8 grid: entry (i, j, k) counts
    the occupied voxels with indices below i, j and k."""
    nx, ny, nz = obstacles.shape
    s = np.zeros((nx + 1, ny + 1, nz + 1), np.int32)
    for i in range(nx):
        for j in range(ny):
            for k in range(nz):
                s[i + 1, j + 1, k + 1] = ((obstacles[i, j, k] != 0) + s[i, j + 1, k + 1]
                                          + s[i + 1, j, k + 1] + s[i + 1, j + 1, k]
                                          - s[i, j, k + 1] - s[i, j + 1, k] - s[i + 1, j, k]
                                          + s[i, j, k])
    return s


@numba.njit(cache=True)
def spheres_clear_of_voxels(spheres, obstacles, sums, grid_origin, res):
    """True when no sphere of (S, 4) overlaps an obstacle voxel: `not any(spheres_hit_voxels)`,
    but a sphere whose box of voxels holds none (sums: occupancy_sums(obstacles)) is not
    walked voxel by voxel."""
    for s in range(spheres.shape[0]):
        cx, cy, cz, r = spheres[s, 0], spheres[s, 1], spheres[s, 2], spheres[s, 3]
        i0, i1, j0, j1, k0, k1 = _voxel_box(cx, cy, cz, r, obstacles.shape, grid_origin, res)
        if i0 > i1 or j0 > j1 or k0 > k1:
            continue
        a, b, c, d, e, f = i0, i1 + 1, j0, j1 + 1, k0, k1 + 1
        inside = (sums[b, d, f] - sums[a, d, f] - sums[b, c, f] - sums[b, d, e]
                  + sums[a, c, f] + sums[a, d, e] + sums[b, c, e] - sums[a, c, e])
        if inside > 0 and _sphere_hits_voxels(cx, cy, cz, r, obstacles, grid_origin, res):
            return False
    return True


@numba.njit(cache=True)
def spheres_hit_voxels(spheres, obstacles, grid_origin, res):
    """(S, 4) spheres vs a uint8 obstacle grid -> (S,) bool, True where a sphere overlaps the
    box of any obstacle voxel (sphere-box distance test)."""
    out = np.zeros(spheres.shape[0], np.bool_)
    for s in range(spheres.shape[0]):
        out[s] = _sphere_hits_voxels(spheres[s, 0], spheres[s, 1], spheres[s, 2],
                                     spheres[s, 3], obstacles, grid_origin, res)
    return out


@numba.njit(cache=True)
def sets_hitting_voxels(sphere_sets, obstacles, grid_origin, res):
    """(W, S, 4) sphere sets (one per waypoint) vs a uint8 obstacle grid -> how many sets
    have a sphere overlapping an obstacle voxel (int)."""
    count = 0
    for w in range(sphere_sets.shape[0]):
        for s in range(sphere_sets.shape[1]):
            if _sphere_hits_voxels(sphere_sets[w, s, 0], sphere_sets[w, s, 1],
                                   sphere_sets[w, s, 2], sphere_sets[w, s, 3], obstacles,
                                   grid_origin, res):
                count += 1
                break
    return count


@numba.njit(cache=True)
def _spheres_hit_static(spheres, static_spheres, boxes, margin):
    out = np.zeros(spheres.shape[0], dtype=np.bool_)
    for s in range(spheres.shape[0]):
        cx, cy, cz, r = spheres[s, 0], spheres[s, 1], spheres[s, 2], spheres[s, 3]
        hit = False
        for m in range(static_spheres.shape[0]):
            dx = cx - static_spheres[m, 0]
            dy = cy - static_spheres[m, 1]
            dz = cz - static_spheres[m, 2]
            if np.sqrt(dx * dx + dy * dy + dz * dz) < r + static_spheres[m, 3] + margin:
                hit = True
                break
        if not hit:
            for b in range(boxes.shape[0]):
                gx = max(max(boxes[b, 0, 0] - cx, cx - boxes[b, 1, 0]), 0.0)
                gy = max(max(boxes[b, 0, 1] - cy, cy - boxes[b, 1, 1]), 0.0)
                gz = max(max(boxes[b, 0, 2] - cz, cz - boxes[b, 1, 2]), 0.0)
                if np.sqrt(gx * gx + gy * gy + gz * gz) < r + margin:
                    hit = True
                    break
        out[s] = hit
    return out


@numba.njit(cache=True)
def spheres_clear(spheres, floor, static_spheres, static_lo, static_hi, static_radius, boxes):
    """True when every sphere s of (S, 4) clears the floor (S,) (its lowest point at or above
    floor[s]), every static sphere (M, 4) and every box (B, 2, 3): `spheres_hit_static` with
    no margin plus the table test, in one compiled pass. static_lo, static_hi (3,): the box
    of the static spheres' centres, static_radius their largest radius: a sphere farther from
    that box than its radius plus static_radius is not tested against each of them."""
    for s in range(spheres.shape[0]):
        cx, cy, cz, r = spheres[s, 0], spheres[s, 1], spheres[s, 2], spheres[s, 3]
        if cz - r < floor[s]:
            return False
        gx = max(max(static_lo[0] - cx, cx - static_hi[0]), 0.0)
        gy = max(max(static_lo[1] - cy, cy - static_hi[1]), 0.0)
        gz = max(max(static_lo[2] - cz, cz - static_hi[2]), 0.0)
        if np.sqrt(gx * gx + gy * gy + gz * gz) < r + static_radius:
            for m in range(static_spheres.shape[0]):
                dx = cx - static_spheres[m, 0]
                dy = cy - static_spheres[m, 1]
                dz = cz - static_spheres[m, 2]
                if np.sqrt(dx * dx + dy * dy + dz * dz) < r + static_spheres[m, 3]:
                    return False
        for b in range(boxes.shape[0]):
            gx = max(max(boxes[b, 0, 0] - cx, cx - boxes[b, 1, 0]), 0.0)
            gy = max(max(boxes[b, 0, 1] - cy, cy - boxes[b, 1, 1]), 0.0)
            gz = max(max(boxes[b, 0, 2] - cz, cz - boxes[b, 1, 2]), 0.0)
            if np.sqrt(gx * gx + gy * gy + gz * gz) < r:
                return False
    return True


def spheres_hit_static(spheres: np.ndarray, static_spheres: np.ndarray, boxes: np.ndarray,
                       margin: float = 0.0) -> np.ndarray:
    """(S, 4) spheres against fixed obstacles -> (S,) bool, True where a sphere comes within
    `margin` metres of one of `static_spheres` (M, 4) or of an axis-aligned box of `boxes`
    (B, 2, 3) (lower and upper corners). All world frame, metres. A numba loop (the motion
    planner calls it for every configuration it checks); the numpy reference is in
    tests/robot/test_motion.py."""
    return _spheres_hit_static(np.ascontiguousarray(spheres, dtype=np.float64),
                               np.ascontiguousarray(static_spheres, dtype=np.float64).reshape(
                                   -1, 4),
                               np.ascontiguousarray(boxes, dtype=np.float64).reshape(-1, 2, 3),
                               float(margin))
