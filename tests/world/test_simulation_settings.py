"""The simulator's settings (`AgentConfig.simulation`): anti-aliasing, noslip and the first
settle reach MuJoCo and the record, change only what they say, and are checked."""

import mujoco
import numpy as np
import pytest

from cluttersearch.agent import AgentConfig
from cluttersearch.config import ConfigError, with_settings
from cluttersearch.world.scene import find_scene, load_scene
from cluttersearch.world.settings import SimulationConfig
from cluttersearch.world.sim import SimWorld


def test_anti_aliasing_changes_only_the_colour_image():
    """render_samples 0 and 4 draw the same depth and labels; colour differs at edges only."""
    scene = load_scene(find_scene("C1"))
    frames = {}
    for samples in (4, 0):
        with SimWorld(scene, np.random.default_rng(0), renderer="opengl",
                      simulation=SimulationConfig(render_samples=samples)) as world:
            assert world.model.vis.quality.offsamples == samples
            frames[samples] = world.observe()
    a, b = frames[4], frames[0]
    assert np.array_equal(a.ground_truth_labels, b.ground_truth_labels)
    assert np.array_equal(a.depth, b.depth, equal_nan=True)
    differ = np.any(a.rgb != b.rgb, axis=2)
    assert 0 < differ.mean() < 0.1  # anti-aliased edges, not the whole image
    change = np.abs(a.rgb.astype(np.int16) - b.rgb.astype(np.int16)).max(axis=2)[differ]
    assert np.median(change) < 32  # mostly blends of a pixel's surfaces, of 255


def test_noslip_and_the_first_settle_reach_mujoco():
    scene = load_scene(find_scene("C1"))
    with SimWorld(scene, np.random.default_rng(0), renderer="raycast") as world:
        assert world.model.opt.noslip_iterations == 3  # the defaults
        assert world.model.opt.enableflags & int(mujoco.mjtEnableBit.mjENBL_SLEEP)
        asleep = world.object_states()
    with SimWorld(scene, np.random.default_rng(0), renderer="raycast",
                  simulation=SimulationConfig(noslip_iterations=0, first_settle="awake")
                  ) as world:
        assert world.model.opt.noslip_iterations == 0
    with SimWorld(scene, np.random.default_rng(0), renderer="raycast",
                  simulation=SimulationConfig(first_settle="awake")) as world:
        awake = world.object_states()
    # the objects come to rest where they did when every body was simulated to the end
    for a, b in zip(asleep, awake, strict=True):
        assert a.name == b.name
        assert np.linalg.norm(np.subtract(a.position, b.position)) < 0.001
    with SimWorld(scene, np.random.default_rng(0), renderer="raycast", physics="awake",
                  simulation=SimulationConfig(first_settle="sleep")) as world:
        # physics "awake" never sleeps, whatever the first settle says
        assert not world.model.opt.enableflags & int(mujoco.mjtEnableBit.mjENBL_SLEEP)


def test_bad_simulation_settings_name_the_key():
    with pytest.raises(ValueError, match="render_samples -1"):
        SimulationConfig(render_samples=-1)
    with pytest.raises(ValueError, match="first_settle 'quick'"):
        SimulationConfig(first_settle="quick")
    with pytest.raises(ConfigError, match="simulation.noslip_iterations"):
        with_settings(AgentConfig(), {"simulation.noslip_iterations": 1000}, "--set")
    config = with_settings(AgentConfig(), {"simulation.render_samples": 0}, "--set")
    assert config.simulation.render_samples == 0
