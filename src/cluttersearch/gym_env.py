"""The search task as a Gymnasium environment (`gym` extra: pip install 'cluttersearch[gym]').

`ClutterSearchEnv`: `reset(seed)` builds a scene in simulation (a built-in name such as "D1",
a scene file, or "random-sparse" / "random-dense", a scene generated from the seed) and returns
the head camera's RGB-D frame with the camera model and the joint state. An action is one of
the paper's primitives with its parameters:

    primitive   Discrete(3): 0 push, 1 slide, 2 pick (Pick is for the target only, as in the
                paper: a pick of anything else is infeasible)
    point       (2,) metres, table frame: the object acted on is the one of the agent's belief
                whose prism centroid is nearest this point
    angle       (1,) radians: the push direction; for slide and pick, the grasp whose closing
                direction is nearest this angle
    push_steps  Discrete(6): 15 + n steps of 1.5 cm (the authors' 15-20)
    goal        (2,) metres: where a slide drags the object
    turn        (1,) radians in [-pi/2, pi/2]: how far a slide turns it

The belief is the agent's (`agent` names it, as everywhere: baseline, memory, completion,
full): the environment perceives every frame with that agent's stages, so memory and
completion work as in an episode. An action the robot cannot run (no object, no grasp, no
IK solution or path for any arm) moves nothing, costs a step, and says why in info["why"].
An action outside the action space (a missing key, a wrong shape, a non-finite or
out-of-range value) raises ValueError naming the field, before anything runs; `step` before
`reset`, or after the episode ended, raises gymnasium.error.ResetNeeded.

Reward: the paper's reward of the executed action, w . (information gain, dispersion,
direction, collisions) on the belief it was planned on (planning/reward.py); 0 for an action
that could not run. An episode ends as the paper's does: terminated when the target is lifted
clear (info["success"]) or has left the table; truncated at the move limit (3 x the non-target
objects). `CandidateActions` wraps the environment with a discrete action space over the
planner's own scored candidates, for learning a selection policy.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

try:
    import gymnasium as gym
    from gymnasium import spaces
    from gymnasium.error import ResetNeeded
except ImportError as exc:  # pragma: no cover - the message is the point
    raise ImportError("the Gymnasium environment needs gymnasium: "
                      "pip install 'cluttersearch[gym]'") from exc

from .agent import AgentConfig, make_agent
from .experiments.episode import LIFT_HEIGHT, episode_rngs
from .planning.primitives import (
    PUSH_STEPS,
    SLIDE_MAX_YAW,
    make_pick,
    push_candidate,
    slide_candidate,
)
from .planning.prism import prism_grasps
from .types import Observation
from .world.scene import Scene, find_scene, load_scene
from .world.sim import SimReferee, SimWorld

PRIMITIVES = ("push", "slide", "pick")
MAX_DEPTH = 100.0  # metres; the depth observation is clipped to it (0 = no return)
RANDOM_SCENES = {"random-sparse": "sparse", "random-dense": "dense"}


def _is_integer(value: Any) -> bool:
    """A Python or numpy integer (a 0-d integer array too), not a bool."""
    if isinstance(value, (bool, np.bool_)):
        return False
    return isinstance(value, (int, np.integer)) or (
        isinstance(value, np.ndarray) and value.shape == ()
        and np.issubdtype(value.dtype, np.integer))


def _box(low, high, shape, dtype=np.float64) -> spaces.Box:
    return spaces.Box(low=np.full(shape, low, dtype), high=np.full(shape, high, dtype),
                      dtype=dtype)


class ClutterSearchEnv(gym.Env):
    """Retrieve the hidden target (module docstring). scene: built-in name, file, or
    "random-sparse" / "random-dense"; agent: whose perception builds the belief."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 1}

    def __init__(self, scene: str = "C1", agent: str = "baseline",
                 config: AgentConfig | None = None, renderer: str = "auto",
                 depth_noise: str | None = None, render_mode: str | None = None):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode {render_mode!r}: expected None or 'rgb_array'")
        self.scene_ref, self.agent_name = scene, agent
        self.config = config or AgentConfig()
        self.renderer, self.depth_noise, self.render_mode = renderer, depth_noise, render_mode
        template = self._template_scene()
        width, height = template.camera.image_size
        self._arms = template.robot.build().arm_names
        ws = template.workspace
        self.observation_space = spaces.Dict({
            "rgb": _box(0, 255, (height, width, 3), np.uint8),
            "depth": _box(0.0, MAX_DEPTH, (height, width), np.float32),
            "K": _box(-1e5, 1e5, (3, 3)),
            "world_from_camera": _box(-100.0, 100.0, (4, 4)),
            "joint_positions": _box(-2 * np.pi, 2 * np.pi, (7 * len(self._arms),)),
        })
        lo, hi = np.array([ws.x[0], ws.y[0]]), np.array([ws.x[1], ws.y[1]])
        self.action_space = spaces.Dict({
            "primitive": spaces.Discrete(len(PRIMITIVES)),
            "point": spaces.Box(lo, hi, dtype=np.float64),
            "angle": _box(-np.pi, np.pi, (1,)),
            "push_steps": spaces.Discrete(PUSH_STEPS[1] - PUSH_STEPS[0] + 1),
            "goal": spaces.Box(lo, hi, dtype=np.float64),
            "turn": _box(-SLIDE_MAX_YAW, SLIDE_MAX_YAW, (1,)),
        })
        self.world: SimWorld | None = None
        self._ended = False
        self._generated: dict[int, Scene] = {}  # random scenes by seed

    # ------------------------------------------------------------------ episode
    def _template_scene(self) -> Scene:
        if self.scene_ref in RANDOM_SCENES:
            from .world.generate import draw  # the layout of the space only: no checks
            from .world.scene import parse_scene

            return parse_scene(draw(np.random.default_rng(0), RANDOM_SCENES[self.scene_ref],
                                    "template"))
        return load_scene(find_scene(self.scene_ref))

    def _scene(self, seed: int) -> Scene:
        if self.scene_ref in RANDOM_SCENES:
            from .world.generate import generate_scene

            if seed not in self._generated:  # generating checks by simulating: seconds
                self._generated[seed] = generate_scene(seed, RANDOM_SCENES[self.scene_ref]).scene
            return self._generated[seed]
        return load_scene(find_scene(self.scene_ref))

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        episode_seed = seed if seed is not None else int(self.np_random.integers(2**31 - 1))
        self.close()
        self.scene = self._scene(episode_seed)
        world_rng, self._agent_rng = episode_rngs(episode_seed)
        self.world = SimWorld(self.scene, world_rng, renderer=self.renderer,
                              depth_noise=self.depth_noise, execution=self.config.execution)
        self.referee = SimReferee(self.world, LIFT_HEIGHT)
        self.robot = self.world.robot
        self.agent = make_agent(self.agent_name, self.scene.workspace, self.robot, self.config,
                                self.world.target_shape())
        self.actions = 0
        self.max_actions = self.scene.max_actions
        self._ended = False
        self._perceive(self.world.observe())
        return self._obs(), {"seed": episode_seed, "scene": self.scene.name,
                             "max_actions": self.max_actions}

    def _perceive(self, observation: Observation) -> None:
        self.observation = observation
        self.seen = self.agent.perceive(observation)

    def _obs(self) -> dict[str, np.ndarray]:
        """New arrays on every call (a caller may keep and change them)."""
        o = self.observation
        depth = np.clip(np.nan_to_num(o.depth, nan=0.0), 0.0, MAX_DEPTH).astype(np.float32)
        return {"rgb": o.rgb.copy(), "depth": depth,
                "K": o.K.astype(np.float64, copy=True),
                "world_from_camera": o.world_from_camera.astype(np.float64, copy=True),
                "joint_positions": np.concatenate([o.joint_positions[a] for a in self._arms])}

    # ------------------------------------------------------------------ actions
    def candidate(self, action: dict[str, Any]):
        """The primitive an action names on the current belief, or (None, why not)."""
        belief = self.seen.belief
        if not belief.object_voxels:
            return None, "the belief holds no object segments"
        planner = self.agent.planner
        prisms = planner.prisms(belief)
        point = np.asarray(action["point"], np.float64)
        label = min(prisms, key=lambda k: float(np.linalg.norm(prisms[k].centroid_xy - point)))
        prism = prisms[label]
        primitive = PRIMITIVES[int(action["primitive"])]
        angle = float(np.asarray(action["angle"]).reshape(-1)[0])
        if primitive == "push":
            return push_candidate(label, prism, angle,
                                  PUSH_STEPS[0] + int(action["push_steps"])), ""
        if primitive == "pick" and label != belief.target_label:
            return None, f"Pick is for the target; object {label} is not it"
        grasps = prism_grasps(prism, planner.max_opening)
        if primitive == "pick" and self.seen.target_grasps:  # the target's known shape
            grasps = self.seen.target_grasps
        if not grasps:
            return None, f"object {label} has no grasp the gripper can open around"
        grasp = min(grasps, key=lambda g: abs(np.angle(np.exp(2j * (g.yaw - angle)))))
        if primitive == "slide":
            turn = float(np.asarray(action["turn"]).reshape(-1)[0])
            return slide_candidate(label, prism, grasp, np.asarray(action["goal"]), turn), ""
        return make_pick(label, prism, grasp, self.scene.workspace, self._agent_rng, True), ""

    def check_action(self, action: Any) -> dict[str, Any]:
        """The action as plain values, or ValueError naming the field that is missing, of the
        wrong shape, not finite, or outside the action space (nothing is clipped: a Slide goal
        off the table is an error, not a long drag)."""
        if not isinstance(action, Mapping):
            raise ValueError(f"an action is a dict with keys {', '.join(self.action_space)}, "
                             f"got {type(action).__name__}")
        out: dict[str, Any] = {}
        for key, space in self.action_space.spaces.items():
            if key not in action or action[key] is None:
                raise ValueError(f"action[{key!r}]: missing")
            value = action[key]
            if isinstance(space, spaces.Discrete):
                if not _is_integer(value):
                    raise ValueError(f"action[{key!r}]: expected an integer in "
                                     f"0..{space.n - 1}, got {value!r}")
                index = int(value)
                if not 0 <= index < space.n:
                    raise ValueError(f"action[{key!r}]: expected an integer in "
                                     f"0..{space.n - 1}, got {index}")
                out[key] = index
                continue
            try:
                array = np.asarray(value, dtype=np.float64).reshape(space.shape)
            except (TypeError, ValueError):
                raise ValueError(f"action[{key!r}]: expected {space.shape[0]} numbers, got "
                                 f"{value!r}") from None
            if not np.all(np.isfinite(array)):
                raise ValueError(f"action[{key!r}]: not finite: {array.tolist()}")
            if np.any(array < space.low) or np.any(array > space.high):
                raise ValueError(f"action[{key!r}]: {array.tolist()} is outside "
                                 f"[{space.low.tolist()}, {space.high.tolist()}]")
            out[key] = array
        return out

    def step(self, action: dict[str, Any]):
        """One action (module docstring), checked first (`check_action`)."""
        self._check_running()
        candidate, why = self.candidate(self.check_action(action))
        return self.step_candidate(candidate, why)

    def _check_running(self) -> None:
        if self.world is None:
            raise ResetNeeded("call reset() before step()")
        if self._ended:
            raise ResetNeeded("the episode has ended (terminated or truncated): call reset()")

    def step_candidate(self, candidate, why: str = ""):
        """Run one candidate primitive if an arm can (or count a step that could not run,
        with why)."""
        self._check_running()
        executable = None
        if candidate is not None:
            executable, why = self.agent.planner.exact(candidate, self.seen.belief,
                                                       self.seen.shadows, self.observation,
                                                       self._agent_rng)
        return self.step_action(executable, why)

    def step_action(self, executable, why: str = ""):
        """Run an executable action (types.Action, planned on the current belief), or count a
        step that moves nothing when it is None."""
        self._check_running()
        self.actions += 1
        reward, info = 0.0, {"executed": executable is not None, "why": why}
        self.agent.will_execute(executable, self.seen.object_ids, self.seen.belief)
        if executable is not None:
            self.world.execute(executable)
            reward = float(executable.reward.total)
            info.update(primitive=executable.primitive, object=executable.object_label,
                        arm=executable.arm, reward_terms=executable.reward.as_dict())
        success = self.referee.target_lifted()
        recovery = None if success or executable is None else executable.recovery()
        if recovery is not None:  # a target Pick that did not lift it: let go, go home
            self.world.execute(recovery)
        left = not self.referee.target_in_workspace()
        terminated = success or left
        truncated = not terminated and self.actions >= self.max_actions
        self._ended = terminated or truncated
        info.update(success=success, actions=self.actions,
                    failure="target left the workspace" if left else
                    (f"move limit reached ({self.max_actions} actions)" if truncated else None))
        if not terminated:
            self._perceive(self.world.observe())
        return self._obs(), reward, terminated, truncated, info

    def render(self):
        if self.render_mode == "rgb_array" and self.world is not None:
            return self.observation.rgb.copy()
        return None

    def close(self) -> None:
        if self.world is not None:
            self.world.close()
            self.world = None


class CandidateActions(gym.Wrapper):
    """A discrete action over the planner's own candidates. After every frame the planner
    samples and scores its candidates (the target's picks, pushes and slides) and checks them
    in its own order (the target's picks first, then best estimate first) until `slots` are
    executable or its IK budget is spent; slot i holds the i-th executable one in that order
    (the target's picks first, then by exact reward), so slot 0 is what the planner would do.
    The observation gains "candidates" (slots, 10) float64: one-hot primitive (3), the
    acted-on object's centroid x, y (m), the reward terms (information, dispersion,
    direction, collisions, total), zeros in unused slots; and "action_mask" (slots,) int8, 1
    where a candidate is. An unused slot moves nothing and costs a step."""

    FEATURES = 10

    def __init__(self, env: ClutterSearchEnv, slots: int = 16):
        super().__init__(env)
        self.slots = slots
        self.action_space = spaces.Discrete(slots)
        self.observation_space = spaces.Dict({
            **env.observation_space.spaces,
            "candidates": _box(-1e9, 1e9, (slots, self.FEATURES)),
            "action_mask": spaces.Box(0, 1, (slots,), np.int8),
        })
        self.actions: list = []  # this frame's executable candidates (types.Action), best first

    def _with_candidates(self, obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        env: ClutterSearchEnv = self.env.unwrapped
        seen, planner = env.seen, env.agent.planner
        scored = planner.scored_candidates(seen.belief, seen.shadows, env.observation,
                                           env._agent_rng, seen.target_grasps)
        target = seen.belief.target_label
        scored.sort(key=lambda s: (not (s.candidate.primitive == "pick"
                                        and s.candidate.label == target), -s.reward.total))
        self.actions = []
        checks = planner.exact_each([c.candidate for c in scored[:planner.config.max_ik_checks]],
                                    seen.belief, seen.shadows, env.observation, env._agent_rng)
        for action, _ in checks:
            if action is not None:
                self.actions.append(action)
                if len(self.actions) == self.slots:
                    break
        # as the planner chooses: a pick of the target when there is one, else the best reward
        self.actions.sort(key=lambda a: (not a.is_target, -a.reward.total))
        features = np.zeros((self.slots, self.FEATURES))
        mask = np.zeros(self.slots, np.int8)
        prisms = planner.prisms(seen.belief) if self.actions else {}
        for i, action in enumerate(self.actions):
            r = action.reward
            features[i, PRIMITIVES.index(action.primitive)] = 1.0
            features[i, 3:5] = prisms[action.object_label].centroid_xy
            features[i, 5:] = (r.information, r.dispersion, r.direction, r.collision, r.total)
            mask[i] = 1
        return {**obs, "candidates": features, "action_mask": mask}

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        return self._with_candidates(obs), info

    def step(self, action):
        env: ClutterSearchEnv = self.env.unwrapped
        env._check_running()
        if not _is_integer(action):
            raise ValueError(f"action: expected a slot index in 0..{self.slots - 1}, got "
                             f"{action!r}")
        index = int(action)
        if not 0 <= index < self.slots:
            raise ValueError(f"action: expected a slot index in 0..{self.slots - 1}, got {index}")
        if index < len(self.actions):
            obs, reward, terminated, truncated, info = env.step_action(self.actions[index])
        else:
            obs, reward, terminated, truncated, info = env.step_candidate(
                None, f"slot {index} holds no candidate ({len(self.actions)} this frame)")
        if not terminated:
            obs = self._with_candidates(obs)
        else:
            self.actions = []
            obs = {**obs, "candidates": np.zeros((self.slots, self.FEATURES)),
                   "action_mask": np.zeros(self.slots, np.int8)}
        return obs, reward, terminated, truncated, info


MAX_EPISODE_STEPS = 300
"""The registration's step limit, a bound above every scene's own move limit (3 x its
non-target objects), which truncates first."""
gym.register(id="cluttersearch/Search-v0", entry_point="cluttersearch.gym_env:ClutterSearchEnv",
             max_episode_steps=MAX_EPISODE_STEPS)
