"""The Gymnasium environment: it passes Gymnasium's own checker, its episodes are the paper's
(a pick of the target ends one with success), and the discrete wrapper runs the planner's
candidates."""

from __future__ import annotations

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium", reason="the Gymnasium environment needs [gym]")

from cluttersearch.gym_env import CandidateActions, ClutterSearchEnv  # noqa: E402


def test_the_environment_passes_gymnasiums_checker():
    from gymnasium.utils.env_checker import check_env

    env = ClutterSearchEnv("C1", depth_noise="none")
    check_env(env, skip_render_check=True)
    env.close()


def test_the_discrete_wrapper_passes_the_checker_and_retrieves_the_target():
    from gymnasium.utils.env_checker import check_env

    env = CandidateActions(ClutterSearchEnv("A"), slots=4)
    check_env(env, skip_render_check=True)
    obs, info = env.reset(seed=0)
    assert obs["action_mask"].sum() > 0 and obs["candidates"].shape == (4, 10)
    total, terminated, truncated, steps = 0.0, False, False, 0
    while not (terminated or truncated):  # always slot 0: what the planner would do
        obs, reward, terminated, truncated, info = env.step(0)
        total += reward
        steps += 1
    assert info["success"], info
    assert steps == info["actions"] <= 4 and total > 0  # the wrapper needs 3 on A seed 0
    env.close()


def test_a_pick_of_a_non_target_moves_nothing_and_says_why():
    env = ClutterSearchEnv("C1")
    obs, _ = env.reset(seed=0)
    belief = env.seen.belief
    other = next(k for k in belief.object_voxels if k != belief.target_label)
    point = env.agent.planner.prisms(belief)[other].centroid_xy
    action = {"primitive": 2, "point": point, "angle": np.zeros(1), "push_steps": 0,
              "goal": point, "turn": np.zeros(1)}
    before = env.world.object_states()
    obs, reward, terminated, truncated, info = env.step(action)
    assert not info["executed"] and "Pick is for the target" in info["why"] and reward == 0.0
    after = env.world.object_states()
    assert all(np.allclose(a.position, b.position) for a, b in zip(before, after, strict=True))
    env.close()


def test_the_environment_is_registered():
    env = gym.make("cluttersearch/Search-v0", scene="C1")
    assert isinstance(env.unwrapped, ClutterSearchEnv)
    env.close()


def test_a_random_scene_is_made_from_the_reset_seed():
    env = ClutterSearchEnv("random-sparse")
    obs, info = env.reset(seed=3)
    assert info["scene"] == "sparse-0003" and env.observation_space.contains(obs)
    first = [s.position for s in env.world.object_states()]
    env.reset(seed=3)
    assert all(np.allclose(a, b.position) for a, b in zip(first, env.world.object_states(),
                                                          strict=True))
    env.close()
