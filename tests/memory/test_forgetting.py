"""Free space that can be wrong: what an action disturbed is forgotten, unobserved free space
decays, and the counters that measure it."""

from __future__ import annotations

import numpy as np

from cluttersearch.mapping.belief import Belief, SensorModel, logit
from cluttersearch.mapping.grid import VoxelGrid
from cluttersearch.memory.decay import decay_free
from cluttersearch.memory.disturbed import disturbed_columns
from cluttersearch.types import Action, RewardTerms

GRID = VoxelGrid.over_box((-0.3, -0.3, 0.0), (0.3, 0.3, 0.2), 0.01)


def _action(primitive, parameters, motion=None):
    return Action(primitive, 1, parameters, RewardTerms(0, 0, 0, 0, 0),
                  predicted_motion=motion)


def test_a_push_disturbs_its_stroke_and_the_object_s_sweep_widened():
    voxels = np.array([[30, 30, 2], [31, 30, 2], [30, 31, 2]])  # near (0.005, 0.005)
    motion = np.eye(4)
    motion[0, 3] = 0.10  # 10 cm along +x
    action = _action("push", {"start": [-0.2, 0.0, 0.05], "direction_deg": 0.0, "steps": 10,
                              "step_m": 0.015}, motion)
    cols = disturbed_columns(GRID, action, voxels, widen=0.03)
    ij = lambda x, y: (int((x + 0.3) / 0.01), int((y + 0.3) / 0.01))  # noqa: E731
    assert cols[ij(-0.2, 0.0)] and cols[ij(-0.06, 0.0)]  # the stroke
    assert cols[ij(0.055, 0.005)] and cols[ij(0.105, 0.005)]  # the object on its way
    assert cols[ij(0.05, 0.03)] and not cols[ij(0.05, 0.06)]  # widened by 3 cm, no more
    assert not cols[ij(0.25, 0.25)]
    nothing = disturbed_columns(GRID, _action("pick", {}), None, widen=0.0)
    assert not nothing.any()


def test_unobserved_free_space_decays_to_unknown_after_seven_frames_at_0_9():
    belief = Belief(GRID, SensorModel())
    belief.observed[:] = True
    belief.log_odds[:] = logit(SensorModel().clamp_min)
    hidden = np.zeros(GRID.shape, bool)
    hidden[:5] = True
    frames = 0
    while belief.free[0, 0, 0]:
        decay_free(belief, belief.free & hidden, 0.9, 0.2)
        frames += 1
    assert frames == 7
    assert not belief.observed[0, 0, 0] and belief.free[10, 0, 0]  # the rest stays free
    assert belief.free.sum() == np.prod(GRID.shape) - hidden.sum()


def test_campaign_mechanisms_count_target_picks_and_average_the_counters():
    from cluttersearch.experiments.mechanisms import summarize_mechanisms

    step = {"target_pick": {"lifted": False, "aimed_at_target": False},
            "mechanisms": {"target_free_share": 0.5, "ghost_voxels": 10,
                           "shadow_unseen_share": 0.0, "reward_spread": {"information": 2.0}}}
    lifted = {"target_pick": {"lifted": True, "aimed_at_target": True}, "mechanisms": None}
    out = summarize_mechanisms([{"steps": [step, lifted]}, {"steps": []}])
    assert out["target_picks"] == 2 and out["target_picks_lifted"] == 1
    assert out["target_picks_aimed_at_another_object"] == 1
    assert out["mean_per_step"]["ghost_voxels"] == 10.0
    assert out["median_reward_spread"]["information"] == 2.0


def test_repeated_pushes_count_the_third_and_later_push_in_a_row_of_one_object():
    from cluttersearch.experiments.mechanisms import repeated_pushes, summarize_mechanisms

    def push(object_id: int) -> dict:
        return {"primitive": "push", "object_id": object_id}

    slide = {"primitive": "slide", "object_id": 3}
    steps = [push(3), push(3), push(3), push(3), slide, push(3), push(3), push(4), push(3)]
    assert repeated_pushes(steps) == 2  # the 3rd and 4th; the slide breaks the run
    assert repeated_pushes([push(3), slide, push(3), slide, push(3)]) == 0
    out = summarize_mechanisms([{"steps": steps}, {"steps": [push(1)] * 5}, {"steps": []}])
    assert out["repeated_pushes"] == 5 and out["episodes_with_repeated_pushes"] == 2


def test_memory_forgets_disturbed_free_space_the_frame_does_not_see_again():
    from cluttersearch.mapping.belief import FrameRays
    from cluttersearch.memory import MemoryConfig, VolumetricMemory

    none = np.zeros(GRID.shape, bool)
    carved = none.copy()
    carved[:, :, :5] = True  # the first frame sees the lowest 5 cm free everywhere
    labels = np.zeros(GRID.shape, np.int32)
    first = FrameRays(np.zeros((0, 3)), np.zeros((1, 1), bool), none, carved, np.zeros(3))
    for forget in (True, False):
        memory = VolumetricMemory(GRID, SensorModel(),
                                  MemoryConfig(forget_disturbed=forget, free_alpha_hidden=None))
        memory.update(first, labels, 0, "test")
        seen_again = none.copy()
        seen_again[:, :30, :5] = True  # the next frame sees half the table again
        columns = np.zeros(GRID.shape[:2], bool)
        columns[20:40, 20:40] = True  # what the action disturbed
        second = FrameRays(np.zeros((0, 3)), np.zeros((1, 1), bool), none, seen_again,
                           np.zeros(3))
        belief = memory.update(second, labels, 0, "test", disturbed=columns)
        assert belief.free[25, 25, 2]  # disturbed but seen again: free
        assert belief.free[10, 50, 2]  # not disturbed, unseen: remembered free
        assert bool(belief.free[30, 35, 2]) is (not forget)  # disturbed and unseen: forgotten
        assert (memory.last.forgotten_free == 10 * 20 * 5) is forget


def test_step_counters_say_where_the_hidden_target_lies_in_the_belief():
    from types import SimpleNamespace

    from cluttersearch.experiments.mechanisms import step_counters
    from cluttersearch.mapping.shadows import Shadows

    belief = Belief(GRID, SensorModel())
    ball = GRID.centers(np.array([[30, 30, z] for z in range(4, 8)]))  # 4 voxels, 4-8 cm up
    belief.completed[30, 30, 4:6] = True  # completion claims the lower half of the ball
    belief.labels[30, 30, 4:6] = 1
    # the upper half unknown, in the shadow of object 1 (above MIN_SHADOW_Z = 5 cm)
    shadows = Shadows(np.array([[30, 30, 6], [30, 30, 7], [10, 10, 7], [10, 11, 7], [30, 30, 4]]),
                      np.array([1, 1, 2, 2, 0], np.int32))
    def scored(label, kind, total):
        return SimpleNamespace(candidate=SimpleNamespace(label=label, primitive=kind),
                               reward=SimpleNamespace(total=total, information=10 * total,
                                                      dispersion=1.0))

    decision = SimpleNamespace(belief=belief, shadows=shadows, action=SimpleNamespace(
                               object_label=2, reward=SimpleNamespace(
                                   total=2.0, information=20.0, dispersion=1.0)),
                               segmentation=SimpleNamespace(segment_ids=[1]),
                               plan=SimpleNamespace(candidates=[
                                   scored(1, "push", 0.5), scored(1, "push", 1.5),
                                   scored(1, "slide", 1.0), scored(2, "push", 2.0)]),
                               target=SimpleNamespace(label=0))
    truth = {1: GRID.centers(np.array([[30, 30, 4], [30, 30, 5]]))}
    observation = SimpleNamespace(ground_truth_target_points=ball,
                                  ground_truth_object_points=truth)
    m = step_counters(decision, observation, (0.1, 2.0))  # information and dispersion only
    assert m["target_shadow_share"] == 0.5
    assert m["target_completed_share"] == 0.5
    assert m["shadow_unseen_share"] == 0.5  # object 2 is not among this frame's segments
    assert m["target_occluder_share"] == 0.5  # object 1 hides the ball: half the shadow
    assert m["acted_on_target_occluder"] is False  # the action moves object 2
    assert m["target_occluder_candidates"] == {"push": 2, "slide": 1}
    # the reward preferred object 2's push (2.0) to the occluder's best (1.5)
    assert m["target_occluder_best_reward"] == 1.5 and m["chosen_reward"] == 2.0
    # each weighted term of the two: the ranking turned on information (1.5 against 2.0)
    assert m["target_occluder_best_terms"] == {"information": 1.5, "dispersion": 2.0}
    assert m["chosen_terms"] == {"information": 2.0, "dispersion": 2.0}
    assert m["reward_spread"] == {"information": 1.5, "dispersion": 0.0}
    from cluttersearch.experiments.mechanisms import target_displacement
    moved = SimpleNamespace(ground_truth_target_points=ball + [0.03, 0.04, 0.0])
    assert target_displacement(observation, moved) == 0.05  # metres, centroid to centroid
    assert target_displacement(observation, SimpleNamespace(
        ground_truth_target_points=None)) is None  # no simulator truth: not measured
    decision.target = SimpleNamespace(label=3)  # the frame shows the target: not counted
    m = step_counters(decision, observation, ())
    assert m["target_shadow_share"] is None and m["target_completed_share"] is None
    assert m["target_occluder_share"] is None and m["acted_on_target_occluder"] is None
