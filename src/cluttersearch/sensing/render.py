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


_GL_CONTEXTS: dict[int, object] = {}  # process id -> the offscreen GL context it renders in


def _shared_gl_context():
    """This process's offscreen OpenGL context (MUJOCO_GL's backend), made on first use and
    kept: every renderer of the process draws in it into framebuffers of its own, so a
    campaign worker pays for the context once, not once per episode (about 0.09 s each).
    Keyed by process id: a forked worker makes its own. None when MuJoCo offers no backend
    (then OpenGL calls run in whatever context is current)."""
    import os

    from mujoco.rendering.classic import gl_context

    pid = os.getpid()
    if pid not in _GL_CONTEXTS:
        cls = getattr(gl_context, "GLContext", None)
        _GL_CONTEXTS[pid] = cls(64, 64) if cls is not None else None
    return _GL_CONTEXTS[pid]


class MujocoRenderer:
    """MuJoCo's OpenGL renderer on the shared GL context (`_shared_gl_context`) with a
    rendering context (MjrContext: the model's meshes and textures, offscreen framebuffers)
    of its own, freed by `close`."""

    name = "mujoco-opengl"

    def __init__(self, model: mujoco.MjModel, camera: str, width: int, height: int):
        if width > model.vis.global_.offwidth or height > model.vis.global_.offheight:
            raise ValueError(f"image {width} x {height} larger than the model's offscreen "
                             f"framebuffer {model.vis.global_.offwidth} x "
                             f"{model.vis.global_.offheight} (<visual><global offwidth/>)")
        self.model = model
        self.width, self.height = width, height
        self._gl = _shared_gl_context()
        if self._gl is not None:
            self._gl.make_current()
        self._scene = mujoco.MjvScene(model=model, maxgeom=10000)
        self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150.value)
        self._context.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._camera_name = camera
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._camera.fixedcamid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if self._camera.fixedcamid < 0:
            raise ValueError(f"the model has no camera {camera!r}")
        self._option = mujoco.MjvOption()
        self._option.geomgroup[:] = VISIBLE_GROUPS

    def _bind(self) -> None:
        """Make the shared context current and draw into this renderer's framebuffer (another
        renderer may have drawn into its own since)."""
        if self._context is None:
            raise RuntimeError("render called after close")
        if self._gl is not None:
            self._gl.make_current()
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._context)

    def render(self, data):
        """Two passes: colour, then one segmentation pass whose colour buffer holds the geom
        ids and whose depth buffer the depth (the depth pass of mujoco.Renderer draws the
        same segmentation scene); `render_reference` is mujoco.Renderer's three passes."""
        self._bind()
        mujoco.mjv_updateScene(self.model, data, self._option, None, self._camera,
                               mujoco.mjtCatBit.mjCAT_ALL.value, self._scene)
        mujoco.mjr_render(self._rect, self._scene, self._context)
        rgb = np.empty((self.height, self.width, 3), np.uint8)
        mujoco.mjr_readPixels(rgb, None, self._rect, self._context)
        ids, depth = self._ids_and_depth()
        if self._gl is not None:  # EGL and OSMesa images are upside down
            rgb = np.flipud(rgb)
        depth[(ids < 0) | (depth > MAX_RANGE)] = 0.0
        return np.ascontiguousarray(rgb), depth, ids

    def _ids_and_depth(self) -> tuple[np.ndarray, np.ndarray]:
        """((H, W) int32 geom ids, -1 = none; (H, W) float32 metres) from one segmentation
        pass, converted as mujoco.Renderer converts each (rendering/classic/renderer.py)."""
        scene, context, rect = self._scene, self._context, self._rect
        original = scene.flags.copy()
        try:
            scene.flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = True
            scene.flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = True
            mujoco.mjr_render(rect, scene, context)
            colour = np.empty((self.height, self.width, 3), np.uint8)
            z = np.empty((self.height, self.width), np.float32)
            mujoco.mjr_readPixels(colour, z, rect, context)
        finally:
            np.copyto(scene.flags, original)
        extent = self.model.stat.extent
        zfar = np.float32(self.model.vis.map.zfar * extent)
        znear = np.float32(self.model.vis.map.znear * extent)
        c_coef = -(zfar + znear) / (zfar - znear)
        d_coef = -(np.float32(2) * zfar * znear) / (zfar - znear)
        c_coef = np.float32(-0.5) * c_coef - np.float32(0.5)
        d_coef = np.float32(-0.5) * d_coef
        depth = (d_coef / (z.astype(np.float64) + c_coef)).astype(np.float32)
        image = colour.astype(np.uint32)
        segid = image[:, :, 0] + image[:, :, 1] * (2**8) + image[:, :, 2] * (2**16)
        geom_of = np.full(scene.ngeom + 1, -1, np.int32)
        for g in scene.geoms[:scene.ngeom]:
            if g.segid != -1 and g.objtype == int(mujoco.mjtObj.mjOBJ_GEOM):
                geom_of[g.segid + 1] = g.objid
        ids = geom_of[segid]
        if self._gl is not None:
            ids, depth = np.flipud(ids), np.flipud(depth)
        return np.ascontiguousarray(ids), np.ascontiguousarray(depth)

    def render_reference(self, data):
        """The same images from mujoco.Renderer's public colour, depth and segmentation
        passes, in a GL context of its own (the tests hold `render` to it)."""
        r = mujoco.Renderer(self.model, height=self.height, width=self.width)
        try:
            r.update_scene(data, camera=self._camera_name, scene_option=self._option)
            rgb = r.render().copy()
            r.enable_depth_rendering()
            depth = r.render().astype(np.float32)
            r.disable_depth_rendering()
            r.enable_segmentation_rendering()
            seg = r.render()
        finally:
            r.close()
        ids = np.where(seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), seg[..., 0], -1)
        depth[(ids < 0) | (depth > MAX_RANGE)] = 0.0
        return rgb, depth, ids.astype(np.int32)

    def close(self) -> None:
        if self._context is not None:
            if self._gl is not None:
                self._gl.make_current()
            self._context.free()
            self._context = None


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
