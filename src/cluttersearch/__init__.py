"""cluttersearch: retrieve a target object hidden in dense tabletop clutter.

Implements Price, Jin and Berenson, "Inferring Occluded Geometry Improves Performance when
Retrieving an Object from Dense Clutter" (ISRR 2019) on a MuJoCo simulation of a KUKA iiwa.
"""

import ctypes.util
import os

__version__ = "0.3.0"


def _choose_gl_backend() -> None:
    """Pick MuJoCo's headless GL backend before mujoco is imported: EGL, else OSMesa."""
    if "MUJOCO_GL" in os.environ:
        return
    if ctypes.util.find_library("EGL"):
        os.environ["MUJOCO_GL"] = "egl"
    elif ctypes.util.find_library("OSMesa"):
        os.environ["MUJOCO_GL"] = "osmesa"
        os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")


_choose_gl_backend()
