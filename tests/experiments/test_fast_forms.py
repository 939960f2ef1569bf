"""The fast forms change no decision: an episode with every fast kernel replaced by its
slow reference (the information term, the collision count, the exact ray casting, the sensor
update, the renderer's passes) takes the same actions with the same rewards."""

from __future__ import annotations

import numpy as np
import pytest

from cluttersearch.experiments.episode import run_sim_episode
from cluttersearch.mapping import belief as belief_module
from cluttersearch.mapping.raycast import carve_rays
from cluttersearch.memory import volumetric
from cluttersearch.planning import reward
from cluttersearch.sensing.render import MujocoRenderer
from cluttersearch.world.scene import find_scene, load_scene


def _walked(depth, K, world_from_camera, points, grid_origin, res, shape):
    """carve_projective's result from the voxel walk (every pixel's ray walked)."""
    free, hit = carve_rays(np.ascontiguousarray(world_from_camera[:3, 3]), points,
                           grid_origin, res, shape)
    return hit.astype(bool), free.astype(bool) & ~hit.astype(bool)


def _actions(record):
    return [(s["primitive"], s["object_id"], s["arm"], s["parameters"], s["reward"])
            for s in record["steps"]]


@pytest.mark.parametrize("agent", ["baseline", "full"])
def test_the_reference_forms_take_the_same_actions(agent, monkeypatch):
    scene = load_scene(find_scene("A"))
    fast = run_sim_episode(scene, agent, seed=1, max_actions=2)
    monkeypatch.setattr(reward, "information", reward.information_reference)
    monkeypatch.setattr(reward, "count_colliding", lambda sets, obstacles, belief:
                        reward.count_colliding_reference(list(sets), obstacles, belief))
    monkeypatch.setattr(belief_module, "carve_projective", _walked)
    monkeypatch.setattr(belief_module, "apply_sensor", belief_module.apply_sensor_reference)
    monkeypatch.setattr(volumetric, "apply_sensor", belief_module.apply_sensor_reference)
    monkeypatch.setattr(MujocoRenderer, "render", MujocoRenderer.render_reference)
    slow = run_sim_episode(scene, agent, seed=1, max_actions=2)
    assert fast["steps"] and _actions(fast) == _actions(slow)
    assert fast["success"] == slow["success"]
