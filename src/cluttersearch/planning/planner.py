"""Action selection (paper Algorithm 1, GenMotion) with lazy feasibility checks.

Candidates (PUSH_SAMPLES pushes and SLIDE_SAMPLES slides, the authors' 25 each, plus
PICK_SAMPLES pick-and-place moves of non-targets) are scored first with a reward whose
collision term counts only the hand along its Cartesian path: an upper bound, because the arm
can only add collisions. They are then taken best first: the first time a candidate comes up,
IK is solved along its whole path (each waypoint seeded by the previous) and its start hand
pose is checked against the belief; a feasible candidate gets its exact reward (arm and hand
collisions) and goes back into the queue. When a candidate comes up with its exact reward,
RRT-Connect (`robot/rrt.py`, seeded from the agent's generator) plans a collision-free path
to its first pose; success makes it the action. When the target is visible, its grasps are
tried first and the first feasible one is executed. When no candidate is feasible, the
objects they acted on are excluded and new candidates are sampled for the others, up to
selection_rounds rounds (denser beliefs, as with shape completion, leave some objects without
any collision-free push or grasp).
"""

from __future__ import annotations

import heapq
import itertools
from dataclasses import dataclass, field

import numpy as np

from ..mapping.belief import Belief
from ..mapping.raycast import first_occupied_toward
from ..mapping.shadows import Shadows
from ..robot import iiwa7
from ..robot.collision import RobotSpheres, spheres_hit_voxels
from ..robot.kinematics import RobotKinematics
from ..robot.motion import JointSpacePlanner
from ..robot.rrt import RRTConfig
from ..types import Action, Observation, RewardTerms, TrajectorySegment
from . import reward
from .primitives import Candidate, make_pick, make_push, make_slide
from .prism import Prism, object_prism, prism_grasps
from .selection import ObjectSelector


@dataclass
class PlannerConfig:
    push_samples: int = 25
    slide_samples: int = 25
    pick_samples: int = 5
    tau_greedy: float = 0.9
    weights: tuple[float, float, float, float] = reward.WEIGHTS
    max_ik_checks: int = 40
    grasps_per_slide: int = 3
    motion: RRTConfig = field(default_factory=RRTConfig)  # approach paths (RRT-Connect)
    selection_rounds: int = 3  # when no candidate is feasible, resample without those objects


TARGET_OUT_OF_REACH = ("the target is visible but out of the arm's reach (no grasp of it has an "
                       "IK solution)")


@dataclass
class PlanResult:
    action: Action | None
    reason: str
    scored: int = 0
    checked: int = 0
    notes: list[str] = field(default_factory=list)


class ActionPlanner:
    def __init__(self, base: tuple[float, float, float], workspace, config: PlannerConfig):
        self.kin = RobotKinematics(base)
        self.spheres = RobotSpheres(self.kin)
        self.workspace = workspace
        self.config = config
        self.base = np.asarray(base, dtype=np.float64)
        self._obstacles_for: Belief | None = None  # the belief _obstacles was built from
        self._obstacles: dict[int, np.ndarray] = {}
        self.motion = JointSpacePlanner(self.spheres, self.kin.lower, self.kin.upper,
                                        config=config.motion)
        ready_pose = self.kin.tool_pose(iiwa7.READY_CONFIGURATION)
        hand_world = self.spheres.at(iiwa7.READY_CONFIGURATION)[self.spheres.is_hand]
        tool_from_world = np.linalg.inv(ready_pose)
        self._hand_local = np.column_stack([
            hand_world[:, :3] @ tool_from_world[:3, :3].T + tool_from_world[:3, 3],
            hand_world[:, 3]])

    # ----------------------------------------------------------- geometry
    def hand_spheres(self, pose: np.ndarray) -> np.ndarray:
        """(S, 4) hand spheres at a (4, 4) world_from_tool pose (fingers closed)."""
        c = self._hand_local[:, :3] @ pose[:3, :3].T + pose[:3, 3]
        return np.column_stack([c, self._hand_local[:, 3]])

    def _seeds(self, pose: np.ndarray) -> list[np.ndarray]:
        """IK seeds: READY_CONFIGURATION and a stretched variant, turned toward the pose."""
        aim = np.arctan2(pose[1, 3] - self.base[1], -(pose[0, 3] - self.base[0]))
        seeds = []
        for template in (iiwa7.READY_CONFIGURATION, np.array([0, -0.9, 0, 1.0, 0, -1.2, 0.0])):
            s = template.copy()
            s[0] = -aim
            seeds.append(s)
        return seeds

    def _solve_candidate(self, candidate: Candidate, current: np.ndarray
                         ) -> tuple[list[np.ndarray] | None, str]:
        poses = [p for phase in candidate.phases for p in phase.poses]
        first = None
        for seed in self._seeds(poses[0]):
            r = self.kin.solve(poses[0], seed)
            if r.ok:
                first = r.q
                break
        if first is None:
            return None, "first pose unreachable"
        path, reason = self.kin.solve_path(poses, first)
        if path is None:
            return None, reason
        out, k = [], 0
        for phase in candidate.phases:
            out.append(path[k:k + len(phase.poses)])
            k += len(phase.poses)
        return out, ""

    # ----------------------------------------------------------- planning
    def plan(self, belief: Belief, shadows: Shadows, observation: Observation,
             rng: np.random.Generator) -> PlanResult:
        cfg = self.config
        current = observation.joint_positions
        grid = belief.grid
        motion_rng = rng.spawn(1)[0]  # approach paths; leaves rng's own stream as it is
        if not belief.object_voxels:
            return PlanResult(None, "the belief holds no object segments")
        ctx = reward.build_context(belief, shadows, observation)
        prisms = {k: object_prism(grid.centers(v), grid.resolution)
                  for k, v in belief.object_voxels.items()}
        occupied_all = (belief.labels > 0).astype(np.uint8)
        result = PlanResult(None, "")
        blockers = None
        target = belief.target_label
        if target:
            picks = [make_pick(target, prisms[target], g, self.workspace, rng, True)
                     for g in prism_grasps(prisms[target], iiwa7.MAX_OPENING)]
            whys = []
            for cand in picks:
                action, why = self._try_exact(cand, ctx, belief, occupied_all, current, result,
                                              motion_rng)
                if action is not None:
                    return PlanResult(action, "target visible: pick", result.scored,
                                      result.checked, result.notes)
                whys.append(why)
            blockers = self._blockers(belief, prisms[target], picks)
            if whys and not blockers and all("unreachable" in why for why in whys):
                # nothing is in the way: moving other objects cannot make it reachable
                return PlanResult(None, TARGET_OUT_OF_REACH, result.scored, result.checked,
                                  result.notes)
            result.notes.append(f"target visible but not graspable; blockers {blockers}")
        excluded: set[int] = set()
        for round_index in range(cfg.selection_rounds):
            remaining = {k: w for k, w in (blockers or {}).items() if k not in excluded}
            selector = ObjectSelector(belief, shadows, cfg.tau_greedy, remaining or None,
                                      frozenset(excluded))
            candidates = self._sample_candidates(selector, prisms, rng)
            if not candidates:
                break
            result.scored += len(candidates)
            # the first round's IK budget counts the target's picks too; later ones get their own
            budget = cfg.max_ik_checks + (result.checked if round_index else 0)
            action = self._best_feasible(candidates, ctx, belief, occupied_all, current, result,
                                         budget, motion_rng)
            if action is not None:
                reason = "best feasible candidate"
                if excluded:
                    reason += f" (objects {sorted(excluded)} had none)"
                return PlanResult(action, reason, result.scored, result.checked, result.notes)
            tried = sorted({c.label for c in candidates})
            result.notes.append(f"no feasible action on objects {tried}; sampling others")
            excluded.update(tried)
        if not excluded:
            return PlanResult(None, "no movable object to act on")
        return PlanResult(None, f"no feasible action among {result.scored} candidates "
                          f"({result.checked} checked) on objects {sorted(excluded)}",
                          result.scored, result.checked, result.notes)

    def _sample_candidates(self, selector: ObjectSelector, prisms: dict[int, Prism],
                           rng: np.random.Generator) -> list[Candidate]:
        """The authors' samples: push_samples pushes, slide_samples slides (each over the
        first grasps_per_slide grasps) and pick_samples pick-and-place moves, each of an
        object drawn by the selector."""
        cfg = self.config
        candidates: list[Candidate] = []
        for kind, count in (("push", cfg.push_samples), ("slide", cfg.slide_samples),
                            ("pick", cfg.pick_samples)):
            for _ in range(count):
                label = selector.select(rng)
                if label is None:
                    break
                prism = prisms[label]
                if kind == "push":
                    candidates.append(make_push(label, prism, rng))
                    continue
                grasps = prism_grasps(prism, iiwa7.MAX_OPENING)[: cfg.grasps_per_slide]
                if not grasps:
                    continue
                seed = int(rng.integers(2**31))
                for g in grasps:  # same goal for every grasp of this sample
                    sub = np.random.default_rng(seed)
                    if kind == "slide":
                        candidates.append(make_slide(label, prism, g, self.workspace, sub))
                    else:
                        candidates.append(make_pick(label, prism, g, self.workspace, sub, False))
        return candidates

    def _best_feasible(self, candidates: list[Candidate], ctx, belief: Belief,
                       occupied_all: np.ndarray, current: np.ndarray, result: PlanResult,
                       check_budget: int, motion_rng: np.random.Generator) -> Action | None:
        """Lazy best-first feasibility over the candidates (IK checks until result.checked
        reaches check_budget); the first reachable candidate with its exact reward, or None."""
        grid = belief.grid
        counter = itertools.count()
        queue = []
        for cand in candidates:
            terms = self._score(cand, ctx, belief, None)
            heapq.heappush(queue, (-terms.total, next(counter), False, cand, terms, None))
        while queue:
            _, _, exact, cand, terms, joint_phases = heapq.heappop(queue)
            if not exact:
                if result.checked >= check_budget:
                    continue
                result.checked += 1
                joint_phases, why = self._feasible(cand, belief, occupied_all, current)
                if joint_phases is None:
                    continue
                terms = self._score(cand, ctx, belief, joint_phases)
                heapq.heappush(queue, (-terms.total, next(counter), True, cand, terms,
                                       joint_phases))
                continue
            approach, why = self.motion.plan(current, joint_phases[0][0], occupied_all,
                                             grid.origin, grid.resolution, motion_rng)
            if approach is None:
                result.notes.append(f"{cand.primitive} on {cand.label}: {why}")
                continue
            return self._action(cand, terms, approach, joint_phases, belief)
        return None

    def _try_exact(self, cand, ctx, belief, occupied_all, current, result,
                   motion_rng: np.random.Generator) -> tuple[Action | None, str]:
        """(the action for one candidate, "") if it is feasible and reachable, else
        (None, why not)."""
        result.checked += 1
        joint_phases, why = self._feasible(cand, belief, occupied_all, current)
        if joint_phases is None:
            return None, why
        terms = self._score(cand, ctx, belief, joint_phases)
        g = belief.grid
        approach, why = self.motion.plan(current, joint_phases[0][0], occupied_all, g.origin,
                                         g.resolution, motion_rng)
        if approach is None:
            return None, why
        return self._action(cand, terms, approach, joint_phases, belief), ""

    def _feasible(self, cand: Candidate, belief: Belief, occupied_all: np.ndarray,
                  current: np.ndarray):
        g = belief.grid
        obstacles = occupied_all
        if cand.start_check_excludes_object:
            obstacles = self._obstacles_except(belief, cand.label)
        start = self.hand_spheres(cand.start_check)
        if np.any(start[:, 2] - start[:, 3] < 0.0) or np.any(
                spheres_hit_voxels(start, obstacles, g.origin, g.resolution)):
            return None, "start hand pose collides"
        return self._solve_candidate(cand, current)

    def _score(self, cand: Candidate, ctx, belief: Belief, joint_phases) -> RewardTerms:
        obstacles = self._obstacles_except(belief, cand.label)
        if joint_phases is None:
            sets = [self.hand_spheres(p) for phase in cand.phases for p in phase.poses]
        else:
            sets = [self.spheres.at(q) for phase in joint_phases for q in phase]
        collisions = reward.count_colliding(sets, obstacles, belief)
        return reward.combine(reward.information(ctx, cand), reward.dispersion(ctx, cand),
                              reward.direction(ctx, cand), collisions, self.config.weights)

    def _obstacles_except(self, belief: Belief, label: int) -> np.ndarray:
        """reward.obstacles_except, computed once per label and belief."""
        if self._obstacles_for is not belief:
            self._obstacles_for = belief
            self._obstacles = {}
        if label not in self._obstacles:
            self._obstacles[label] = reward.obstacles_except(belief, label)
        return self._obstacles[label]

    def _blockers(self, belief: Belief, prism: Prism, picks: list[Candidate]) -> dict[int, float]:
        """label -> (gripper poses it blocks + target voxels it hides)."""
        g = belief.grid
        weights: dict[int, float] = {}
        for cand in picks:
            for phase in cand.phases[:2]:
                for pose in phase.poses:
                    s = self.hand_spheres(pose)
                    for label in belief.object_voxels:
                        if label == belief.target_label:
                            continue
                        obs = (belief.labels == label).astype(np.uint8)
                        if np.any(spheres_hit_voxels(s, obs, g.origin, g.resolution)):
                            weights[label] = weights.get(label, 0.0) + 1.0
        target_vox = belief.object_voxels[belief.target_label]
        occupied = ((belief.labels > 0) & (belief.labels != belief.target_label)).astype(np.uint8)
        flat = first_occupied_toward(g.centers(target_vox), belief.camera_position, occupied,
                                     g.origin, g.resolution, g.shape)
        hiders = belief.labels.ravel()[flat[flat >= 0]]
        for label in hiders[hiders > 0]:
            weights[int(label)] = weights.get(int(label), 0.0) + 1.0
        return weights

    def _action(self, cand: Candidate, terms: RewardTerms, approach: np.ndarray,
                joint_phases: list[np.ndarray], belief: Belief) -> Action:
        first_opening = cand.phases[0].gripper_opening
        segments = [TrajectorySegment(approach, first_opening, "approach-path")]
        for phase, q in zip(cand.phases, joint_phases, strict=True):
            segments.append(TrajectorySegment(q, phase.gripper_opening, phase.label, phase.hold_s))
        is_target = cand.label == belief.target_label and cand.primitive == "pick"
        if not is_target:
            last = joint_phases[-1][-1]
            up = last.copy()
            segments.append(TrajectorySegment(np.array([up, iiwa7.HOME_CONFIGURATION]),
                                              None, "return-home"))
        params = dict(cand.parameters)
        return Action(cand.primitive, cand.label, params, terms, segments, is_target)
