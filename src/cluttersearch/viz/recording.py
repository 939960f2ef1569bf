"""A 3D recording of an episode for the rerun viewer (`run --record episode.rrd`).

Every decision is one step of the `step` timeline (0 = the first frame), holding: the camera
(pose and pinhole) with its RGB, depth and segmentation images; the belief's voxels as the
paper's figure 1 draws them (each object its own colour, the target yellow-green, voxels the
completion network added paler, voxels kept by memory but not seen in this frame darker,
shadows grey); the candidate actions the planner scored, at the hand's first contact, with
their rewards; the chosen primitive's hand path (forward kinematics of its joint path); and the
robot's links at the frame's joint state. Written offline to a file (no viewer, no network, no
telemetry); `cluttersearch view FILE` opens it, `recording_steps` reads it back.

rerun is the `viz` extra: pip install 'cluttersearch[viz]'.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..types import Observation
from .overview import label_colours

ENTITIES = (
    "world/camera", "world/camera/image/rgb", "world/camera/image/depth",
    "world/camera/image/segmentation", "world/belief/seen", "world/belief/completed",
    "world/belief/remembered", "world/belief/shadows", "world/plan/candidates",
    "world/plan/hand_path", "world/robot", "episode/decision",
)
"""Every entity logged at every step."""
END_ENTITY = "episode/end"
"""Logged once, at the last step, when the recording is closed: a file without it was cut
short (or written before 0.3.0)."""

TARGET_COLOUR = np.array([200, 225, 76], np.uint8)
SHADOW_COLOUR = np.array([128, 128, 128], np.uint8)
PRIMITIVE_COLOUR = {"push": (230, 120, 30), "slide": (40, 140, 230), "pick": (60, 190, 60)}


class MissingExtra(ImportError):
    """An optional dependency is not installed; the message names the extra."""


def _rerun():
    try:
        os.environ.setdefault("RERUN_TELEMETRY_ENABLED", "false")
        import rerun as rr
    except ImportError as exc:
        raise MissingExtra("recordings need rerun: pip install 'cluttersearch[viz]'") from exc
    return rr


def object_colours(labels: np.ndarray, target_label: int) -> np.ndarray:
    """(N, 3) uint8 colour of each voxel's segment label (N,), the target's fixed."""
    palette = (label_colours(int(labels.max()) if labels.size else 0) * 255).astype(np.uint8)
    colours = palette[labels]
    if target_label:  # label 0 (remembered space no object owns) is never the target
        colours[labels == target_label] = TARGET_COLOUR
    return colours


class EpisodeRecording:
    """Writes one episode's .rrd: call `decision(decision, observation)` for every decision
    (it is the episode loop's on_decision hook) and `close()` at the end (or use `with`)."""

    def __init__(self, path: str | Path, robot, application_id: str = "cluttersearch"):
        rr = self._rr = _rerun()
        from ..robot.kinematics import kinematics_for

        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._rec = rr.RecordingStream(application_id)
        self._rec.save(str(self.path))
        self._kinematics = {arm.name: kinematics_for(arm) for arm in robot.arms}
        self.steps = 0
        self._rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)

    def __enter__(self) -> EpisodeRecording:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Write the end marker (END_ENTITY at the last step) and close the file."""
        if self.steps:
            self._rec.set_time("step", sequence=self.steps - 1)
            self._rec.log(END_ENTITY, self._rr.TextLog(f"end of the recording: {self.steps} "
                                                       "steps"))
        self._rec.flush()
        self._rec.disconnect()

    def decision(self, decision, observation: Observation) -> None:
        rr, rec = self._rr, self._rec
        rec.set_time("step", sequence=self.steps)
        self.steps += 1
        self._camera(observation, decision.segmentation.labels)
        self._belief(decision.belief, decision.shadows)
        self._plan(decision)
        self._robot(observation.joint_positions)
        action = decision.action
        text = (f"{action.primitive} object {action.object_label} ({action.arm} arm), reward "
                f"{action.reward.total:+.3f}: {decision.plan.reason}" if action is not None
                else f"no action: {decision.plan.reason}")
        rec.log("episode/decision", rr.TextLog(text))

    def _camera(self, obs: Observation, segmentation: np.ndarray) -> None:
        rr, rec = self._rr, self._rec
        height, width = obs.depth.shape
        T = obs.world_from_camera
        rec.log("world/camera", rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3]))
        rec.log("world/camera/image", rr.Pinhole(image_from_camera=obs.K,
                                                 resolution=[width, height],
                                                 camera_xyz=rr.ViewCoordinates.RDF))
        rec.log("world/camera/image/rgb", rr.Image(obs.rgb))
        rec.log("world/camera/image/depth", rr.DepthImage(
            np.nan_to_num(obs.depth, nan=0.0).astype(np.float32), meter=1.0))
        rec.log("world/camera/image/segmentation",
                rr.SegmentationImage(segmentation.astype(np.uint16)))

    def _belief(self, belief, shadows) -> None:
        rr, rec = self._rr, self._rec
        grid = belief.grid
        half = [grid.voxel_size / 2] * 3
        labelled = belief.labels > 0
        groups = {
            "seen": labelled & ~belief.completed & ~belief.remembered,
            "completed": labelled & belief.completed,
            # remembered space (with memory's two layers no object owns it: label 0)
            "remembered": belief.occupied & belief.remembered & ~belief.completed,
        }
        for name, mask in groups.items():
            index = np.argwhere(mask)
            colours = object_colours(belief.labels[mask], belief.target_label)
            if name == "completed":  # paler: inferred, not sensed
                colours = (colours * 0.45 + 255 * 0.55).astype(np.uint8)
            elif name == "remembered":  # darker: kept by memory, not seen in this frame
                colours = (colours * 0.5).astype(np.uint8)
            rec.log(f"world/belief/{name}", rr.Boxes3D(
                centers=grid.centers(index), half_sizes=half, colors=colours,
                fill_mode="solid"))
        rec.log("world/belief/shadows", rr.Points3D(
            grid.centers(shadows.voxels), colors=SHADOW_COLOUR,
            radii=grid.voxel_size * 0.25))

    def _plan(self, decision) -> None:
        rr, rec = self._rr, self._rec
        scored = decision.plan.candidates
        points = np.array([s.candidate.phases[1].poses[-1][:3, 3] if len(s.candidate.phases) > 1
                           else s.candidate.phases[0].poses[0][:3, 3] for s in scored]
                          ).reshape(-1, 3)
        rewards = np.array([s.reward.total for s in scored], float)
        labels = [f"{s.candidate.primitive} {s.candidate.label}: {s.reward.total:+.3f}"
                  for s in scored]
        colours = [PRIMITIVE_COLOUR[s.candidate.primitive] for s in scored]
        values = [rr.AnyValues(reward=rewards, primitive=[s.candidate.primitive for s in scored],
                               object=[s.candidate.label for s in scored])] if scored else []
        rec.log("world/plan/candidates", rr.Points3D(points, colors=colours, labels=labels,
                                                      radii=0.006), *values)
        action = decision.action
        strips = []
        if action is not None:
            kin = self._kinematics[action.arm]
            path = np.concatenate([seg.joint_path for seg in action.segments])
            strips = [np.array([kin.tool_pose(q)[:3, 3] for q in path])]
        colour = PRIMITIVE_COLOUR[action.primitive] if action is not None else (0, 0, 0)
        rec.log("world/plan/hand_path", rr.LineStrips3D(strips, colors=colour, radii=0.003))

    def _robot(self, joint_positions) -> None:
        rr, rec = self._rr, self._rec
        strips = []
        for name, kin in self._kinematics.items():
            kin.set(np.asarray(joint_positions[name], float))
            strips.append(kin.data.xpos[1:].copy())  # every body of the arm, base to fingers
        rec.log("world/robot", rr.LineStrips3D(strips, colors=(90, 90, 110), radii=0.02))


def recording_steps(path: str | Path) -> dict[str, list[int]]:
    """Entity path (without the leading /) -> sorted steps at which it was logged, read back
    with rerun's own reader."""
    _rerun()
    from rerun.chunk import RrdReader

    steps: dict[str, set[int]] = {}
    for chunk in RrdReader(str(path)).stream():
        if "step" not in chunk.timeline_names:
            continue
        batch = chunk.to_record_batch()
        values = batch.column("step").to_pylist()
        steps.setdefault(chunk.entity_path.lstrip("/"), set()).update(int(v) for v in values)
    return {k: sorted(v) for k, v in sorted(steps.items())}


def truncation(steps: dict[str, list[int]]) -> str | None:
    """Why a recording (recording_steps) is incomplete, or None when every entity was
    logged at every step up to the end marker."""
    end = steps.get(END_ENTITY)
    logged = [max(v) for k, v in steps.items() if k in ENTITIES and v]
    last = max(logged, default=-1)
    if not end:
        return (f"truncated: no end marker ({END_ENTITY}); the steps it holds end at step "
                f"{last} (or it was written before 0.3.0)")
    gaps = [k for k in ENTITIES if steps.get(k) != list(range(end[-1] + 1))]
    if gaps:
        return f"incomplete: {', '.join(gaps)} not logged at every step 0..{end[-1]}"
    return None
