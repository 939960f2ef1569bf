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


@pytest.fixture(scope="module")
def running_env():
    env = ClutterSearchEnv(scene="A")
    env.reset(seed=0)
    yield env
    env.close()


def _good(env):
    return {"primitive": 0, "point": np.zeros(2), "angle": np.zeros(1), "push_steps": 0,
            "goal": np.zeros(2), "turn": np.zeros(1)}


BAD_ACTIONS = [
    ({"goal": [1e6, 1e6], "primitive": 1}, "goal"),
    ({"angle": [np.nan]}, "angle"),
    ({"angle": [np.inf]}, "angle"),
    ({"goal": [np.nan, 0.0], "primitive": 1}, "goal"),
    ({"point": [np.nan, np.nan]}, "point"),
    ({"point": [100.0, 100.0]}, "point"),
    ({"primitive": 5}, "primitive"),
    ({"primitive": -1}, "primitive"),
    ({"primitive": 1.5}, "primitive"),
    ({"primitive": True}, "primitive"),
    ({"push_steps": -20}, "push_steps"),
    ({"turn": [3.0]}, "turn"),
    ({"point": [0.0, 0.0, 0.0]}, "point"),
    ({"point": None}, "point"),
    ({"point": "here"}, "point"),
]


@pytest.mark.parametrize("change, field", BAD_ACTIONS, ids=[f for _, f in BAD_ACTIONS])
def test_a_bad_action_is_refused_naming_its_field_without_allocating(running_env, change, field):
    import tracemalloc

    action = {**_good(running_env), **change}
    actions_before = running_env.actions
    tracemalloc.start()
    with pytest.raises(ValueError, match=f"action\\['{field}'\\]"):
        running_env.step(action)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < 1_000_000  # bytes: refused before any work
    assert running_env.actions == actions_before  # no step counted


def test_a_missing_key_or_a_non_dict_is_refused(running_env):
    action = _good(running_env)
    del action["goal"]
    with pytest.raises(ValueError, match="action\\['goal'\\]: missing"):
        running_env.step(action)
    with pytest.raises(ValueError, match="an action is a dict"):
        running_env.step([0, 1, 2])
    assert running_env.action_space.contains(_good(running_env))


def test_step_before_reset_and_after_the_end_needs_a_reset():
    from gymnasium.error import ResetNeeded

    env = ClutterSearchEnv(scene="A")
    with pytest.raises(ResetNeeded, match="reset"):
        env.step(_good(env))
    env.reset(seed=0)
    env.max_actions = 1  # end the episode after one step
    *_, terminated, truncated, _ = env.step(_good(env))
    assert terminated or truncated
    with pytest.raises(ResetNeeded, match="ended"):
        env.step(_good(env))
    env.close()


def test_the_registration_gives_a_step_limit():
    from cluttersearch.gym_env import MAX_EPISODE_STEPS

    assert gym.spec("cluttersearch/Search-v0").max_episode_steps == MAX_EPISODE_STEPS
