"""Whether a scene can be played: the checks `scene check` runs in simulation and the scene
generator applies to every draw.

A valid scene file (world.scene) can still be hopeless to play. `playability` builds the
scene in simulation and returns each problem found: the scene does not settle; no object
besides the target (the move limit, 3 per object, is then 0); the target shows in the first
frame (a retrieval scene hides it); an object or the target lies out of the robot's reach
(IK with the hand pointing down 10 cm above the table; for the target also at the heights it
is grasped from, TARGET_GRASP_HEIGHTS); the target's colour is outside the detector's hue
band, so the colour test would never find it.
"""

from __future__ import annotations

import numpy as np

from .scene import Scene, SceneError

TARGET_GRASP_HEIGHTS = (0.06, 0.18)  # metres: a ball's grasp and the approach above it


def scene_detector(scene: Scene, detector=None):
    """The colour test for this scene's target: `detector` (default ColorTargetDetector())
    with the hue range the scene's [target] gives, if it gives one."""
    from dataclasses import replace

    from ..perception.target import ColorTargetDetector

    detector = detector or ColorTargetDetector()
    hue = scene.target.hue_range
    return detector if hue is None else replace(detector, hue_range=hue)


def target_colour_detected(scene: Scene, detector=None) -> bool:
    """Whether the detector's colour test (default: the scene's, `scene_detector`) passes
    the target's colour, lit as the simulator's camera sees it (70 % and 100 % of its
    value)."""
    detector = detector or scene_detector(scene)
    colour = np.asarray(scene.target.color, np.float64)
    pixels = np.array([[colour, colour * 0.7]]).clip(0, 255).astype(np.uint8)  # (1, 2, 3)
    return bool(detector.pixel_mask(pixels).all())


def static_playability(scene: Scene) -> list[str]:
    """The reasons a scene cannot be played that need no simulation: no objects, a target
    colour the detector never finds."""
    problems = []
    if not scene.objects:
        problems.append("no objects besides the target: the move limit (3 per object) is 0")
    if not target_colour_detected(scene):
        problems.append(f"the target's colour {list(scene.target.color)} is outside the "
                        "target detector's hue band: the colour test would never find it")
    return problems


def playability(scene: Scene, check_target_grasp: bool = True, world=None) -> list[str]:
    """Each reason the scene cannot be played (module docstring); [] when it can. world: a
    SimWorld already built for the scene (else one is built and closed here)."""
    from ..robot.reach import ArmReach, reachable_from_above
    from .sim import SimulationUnstable, SimWorld

    problems = static_playability(scene)
    own = world is None
    if own:
        try:
            world = SimWorld(scene, np.random.default_rng(0), depth_noise="none")
        except (SceneError, SimulationUnstable) as exc:
            return [*problems, f"does not settle: {exc}"]
    try:
        labels = world.observe().ground_truth_labels
        shown = int(np.count_nonzero(labels == world.target_label))
        if shown:
            problems.append(f"the target is visible in the first frame ({shown} pixels): a "
                            "retrieval scene hides it")
        reaches = [ArmReach(world.robot, arm) for arm in world.robot.arms]
        for state in world.object_states():
            x, y = state.position[:2]
            if not reachable_from_above(reaches, x, y):
                problems.append(f"{state.name} at ({x:.3f}, {y:.3f}) is out of the robot's "
                                "reach")
            elif state.is_target and check_target_grasp and not all(
                    reachable_from_above(reaches, x, y, h) for h in TARGET_GRASP_HEIGHTS):
                problems.append("the target is out of reach where it is grasped")
    finally:
        if own:
            world.close()
    return problems
