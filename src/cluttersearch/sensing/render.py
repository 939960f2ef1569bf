"""RGB, depth and ground-truth segmentation images of a MuJoCo scene.

`make_renderer` uses MuJoCo's OpenGL renderer (the backend chosen by MUJOCO_GL, which
cluttersearch sets to EGL, else OSMesa, when it is unset) and falls back, with one log line,
to :class:`RayCastRenderer` (mj_multiRay, shaded from the returned normals) when no OpenGL
context can be made. Depth: (H, W) float32 metres along the optical axis, 0 = no return.
Segmentation: (H, W) int32 geom ids, -1 = nothing.
"""

from __future__ import annotations

import logging
from typing import Protocol

import mujoco
import numpy as np

from .camera import pixel_rays

log = logging.getLogger(__name__)
VISIBLE_GROUPS = np.array([1, 1, 1, 0, 0, 0], dtype=np.uint8)  # groups 0-2 are drawn
MAX_RANGE = 8.0  # metres beyond which nothing is returned


class Renderer(Protocol):
    name: str

    def render(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """-> rgb (H, W, 3) uint8, depth (H, W) float32 metres, geom ids (H, W) int32."""
        ...


class MujocoRenderer:
    name = "mujoco-opengl"

    def __init__(self, model: mujoco.MjModel, camera: str, width: int, height: int):
        self._renderer = mujoco.Renderer(model, height=height, width=width)
        self._camera = camera
        self._option = mujoco.MjvOption()
        self._option.geomgroup[:] = VISIBLE_GROUPS

    def render(self, data):
        r = self._renderer
        r.update_scene(data, camera=self._camera, scene_option=self._option)
        rgb = r.render().copy()
        r.enable_depth_rendering()
        depth = r.render().astype(np.float32)
        r.disable_depth_rendering()
        r.enable_segmentation_rendering()
        seg = r.render()
        r.disable_segmentation_rendering()
        ids = np.where(seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), seg[..., 0], -1)
        depth[(ids < 0) | (depth > MAX_RANGE)] = 0.0
        return rgb, depth, ids.astype(np.int32)

    def close(self) -> None:
        self._renderer.close()


class RayCastRenderer:
    """Images without OpenGL: one ray per pixel through mj_multiRay, Lambert-shaded."""

    name = "mujoco-raycast"

    def __init__(self, model: mujoco.MjModel, camera: str, width: int, height: int,
                 K: np.ndarray, world_from_camera: np.ndarray):
        self._model = model
        self._rays = pixel_rays(K, world_from_camera, width, height).reshape(-1, 3)
        self._forward = world_from_camera[:3, 2]
        self._origin = world_from_camera[:3, 3].copy()
        self._shape = (height, width)
        n = len(self._rays)
        self._geomid = np.zeros(n, dtype=np.int32)
        self._dist = np.zeros(n, dtype=np.float64)
        self._normal = np.zeros((n, 3), dtype=np.float64)
        self._vec = np.ascontiguousarray(self._rays.ravel())

    def render(self, data):
        n = len(self._rays)
        mujoco.mj_multiRay(self._model, data, self._origin, self._vec, VISIBLE_GROUPS, 1, -1,
                           self._geomid, self._dist, self._normal.ravel(), n, MAX_RANGE)
        hit = (self._geomid >= 0) & (self._dist > 0)
        z = np.where(hit, self._dist * (self._rays @ self._forward), 0.0)
        rgba = self._model.geom_rgba[np.maximum(self._geomid, 0), :3]
        mat = self._model.geom_matid[np.maximum(self._geomid, 0)]
        rgba = np.where((mat >= 0)[:, None], self._model.mat_rgba[np.maximum(mat, 0), :3], rgba)
        shade = 0.35 + 0.65 * np.abs(np.sum(self._normal.reshape(-1, 3) * self._rays, axis=1))
        rgb = np.where(hit[:, None], rgba * shade[:, None], 0.0)
        h, w = self._shape
        rgb8 = np.clip(rgb * 255.0, 0, 255).astype(np.uint8).reshape(h, w, 3)
        ids = np.where(hit, self._geomid, -1).astype(np.int32).reshape(h, w)
        return rgb8, z.astype(np.float32).reshape(h, w), ids

    def close(self) -> None:
        pass


def make_renderer(model, camera: str, width: int, height: int, K: np.ndarray,
                  world_from_camera: np.ndarray, prefer: str = "auto") -> Renderer:
    """The OpenGL renderer if a context can be made (prefer="auto"|"opengl"), else ray casting."""
    if prefer != "raycast":
        try:
            return MujocoRenderer(model, camera, width, height)
        except Exception as exc:  # no GL context: missing EGL/OSMesa, or no display
            if prefer == "opengl":
                raise
            log.warning("no OpenGL context (%s); using the ray-cast camera instead", exc)
    return RayCastRenderer(model, camera, width, height, K, world_from_camera)
