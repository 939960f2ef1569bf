"""cluttersearch: retrieve a target object hidden in dense tabletop clutter.

Implements Price, Jin and Berenson, "Inferring Occluded Geometry Improves Performance when
Retrieving an Object from Dense Clutter" (ISRR 2019) on a MuJoCo simulation of a KUKA iiwa.

The main names are importable from here (docs/api.md); each loads its module on first use,
so `import cluttersearch` stays light:

    from cluttersearch import load_scene, find_scene, SimWorld, make_agent, run_sim_episode
"""

import ctypes.util
import importlib
import os

__version__ = "0.21.0"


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


_API = {
    # scenes and the simulated world
    "load_scene": "world.scene", "find_scene": "world.scene", "parse_scene": "world.scene",
    "Scene": "world.scene", "SceneError": "world.scene", "SimWorld": "world.sim",
    "SimReferee": "world.sim", "playability": "world.playable",
    # perception and the belief
    "make_segmenter": "perception.segmenters", "SegmenterContext": "perception.segmenters",
    "ColorTargetDetector": "perception.target", "Belief": "mapping.belief",
    "SensorModel": "mapping.belief", "integrate": "mapping.belief", "VoxelGrid": "mapping.grid",
    "compute_shadows": "mapping.shadows", "VolumetricMemory": "memory",
    "MemoryConfig": "memory", "BeliefCompleter": "completion.completer",
    # agents and episodes
    "AGENTS": "registry", "AgentSpec": "registry", "Agent": "agent", "AgentConfig": "agent",
    "make_agent": "agent", "PlannerConfig": "planning.planner", "run_episode":
    "experiments.episode", "run_sim_episode": "experiments.episode",
    "episode_rngs": "experiments.episode",
    # the boundary a real robot implements
    "Observation": "types", "Action": "types", "Segmentation": "types", "World": "types",
    "Referee": "types",
}
__all__ = ["__version__", *_API]


def __getattr__(name: str):
    """The public names (_API), each imported from its module on first use."""
    if name in _API:
        value = getattr(importlib.import_module(f".{_API[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'cluttersearch' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_API))
