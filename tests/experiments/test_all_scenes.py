"""The suite-wide check (dm_control style): every built-in scene and every built agent run
through the same checks: the episode ends with a recorded outcome, the record conforms to the
documented fields, the move limit holds, and observations are finite."""

from __future__ import annotations

import json
import math

import pytest

from cluttersearch.agent import AGENT_SPECS, AGENTS
from cluttersearch.experiments.episode import public, run_sim_episode
from cluttersearch.world.scene import builtin_scene_dir, load_scene
from tests.conftest import SCENES

STEP_KEYS = {"index", "primitive", "object", "object_is_target", "arm", "reward", "parameters",
             "timing_s", "candidates_scored", "candidates_checked", "object_id", "objects_seen",
             "memory", "recovered", "target_pick", "target_refused", "plan_reason",
             "target_unpicked",
             "mechanisms"}
QUICK_LIMIT = 2  # actions: enough to check every stage; whole episodes are measured elsewhere


@pytest.mark.parametrize("agent", AGENTS)
@pytest.mark.parametrize("name", sorted(p.stem for p in builtin_scene_dir().glob("*.toml")))
def test_episode_conforms(name, agent):
    scene = load_scene(SCENES / f"{name}.toml")
    seen = []
    record = public(run_sim_episode(scene, agent, seed=0, max_actions=QUICK_LIMIT,
                                    on_decision=lambda d, obs: seen.append(obs)))
    json.dumps(record)
    assert record["scene"] == name and record["agent"] == agent and record["seed"] == 0
    assert record["segmenter"] == "scenecut" and record["robot"] == "dual-iiwa7"
    assert record["uses_simulator_truth"] is agent.startswith("oracle-")
    assert ("memory" in record) is AGENT_SPECS[agent].memory
    assert record["success"] is (record["failure"] is None)
    assert 0 <= record["actions"] <= QUICK_LIMIT == record["max_actions"]
    assert len(record["steps"]) == record["actions"]
    for step in record["steps"]:
        assert set(step) == STEP_KEYS
        assert step["target_unpicked"] is None or set(step["target_unpicked"]) == {
            "grasps", "dropped", "blocked_by", "infeasible", "blockers"}
        assert step["primitive"] in ("push", "slide", "pick")
        assert step["arm"] in ("left", "right")
        # the paper's primitives: clutter moves by Push and Slide; Pick is the retrieval
        assert step["primitive"] != "pick" or step["object_is_target"]
        assert all(math.isfinite(v) for v in step["reward"].values())
        assert step["object_id"] in step["objects_seen"] or AGENT_SPECS[agent].memory
        assert (step["memory"] is not None) is AGENT_SPECS[agent].memory
        assert (step["target_pick"] is not None) is (step["primitive"] == "pick"
                                                     and step["object_is_target"])
        m = step["mechanisms"]  # the simulator's truth is there, so the counters are
        assert 0.0 <= m["target_free_share"] <= 1.0 and m["ghost_voxels"] >= 0
        assert 0.0 <= m["shadow_unseen_share"] <= 1.0
        # the ball moves a few centimetres at most unless an action shoves it; None: lifted
        assert (m["target_moved_m"] is None) is (record["success"]
                                                 and step is record["steps"][-1])
        assert m["target_moved_m"] is None or 0.0 <= m["target_moved_m"] < 2.0
    for obs in seen:
        assert (obs.depth >= 0).all() and obs.rgb.shape == (*obs.depth.shape, 3)
