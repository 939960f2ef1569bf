"""Replay one episode and say, segment by segment, what the simulator's truth did: which
objects moved (and how far), where the target went, how far the arm lagged its servo targets,
and what the stall guard cut short. How the lost balls of the development set were traced
(docs/decision-layer.md, "Execution that stops when blocked").

    python tools/trace_episode.py runs/dev/scenes/dense-8001.toml completion 1
    python tools/trace_episode.py A baseline 1 --off stall_guard avoid_futile_slides

--off names switches to turn off: `stall_guard` (the world's), an `AgentConfig` field
(`avoid_futile_slides`) or a `PlannerConfig` field (`finger_clearance`, `arm_clearance`,
`safe_return`, `push_unreachable_target`). --set KEY=VALUE takes any setting of
`cluttersearch config` (the `execution.*` ones reach the world):

    python tools/trace_episode.py runs/dev/scenes/sparse-7102.toml baseline 1 \
        --set execution.free_speed_fraction=1.0 --set execution.stall_checks=segment

--notes prints the planner's notes of each decision (why the target's grasps or other
candidates were dropped). --contacts also names, for each segment, the robot bodies that
touched each object (("left_finger_right", "object_5"): how the failed target Picks of
docs/decision-layer.md, "Paths planned with the hand the arm carries", were traced).
"""

from __future__ import annotations

import argparse
from dataclasses import fields, replace

import mujoco
import numpy as np

from cluttersearch.agent import AgentConfig, make_agent
from cluttersearch.config import parse_assignments, with_settings
from cluttersearch.experiments.episode import episode_rngs, run_episode
from cluttersearch.planning.planner import PlannerConfig
from cluttersearch.world.scene import find_scene, load_scene
from cluttersearch.world.sim import SimReferee, SimWorld

MOVED = 0.01  # metres: an object that moved less during a segment is not listed


def config_without(off: list[str]) -> tuple[AgentConfig, bool]:
    """The default AgentConfig with the named switches off, and whether the stall guard is."""
    config = AgentConfig()
    agent_keys = {f.name for f in fields(AgentConfig)}
    planner_keys = {f.name for f in fields(PlannerConfig)}
    for key in off:
        if key not in agent_keys | planner_keys | {"stall_guard"}:
            raise SystemExit(f"--off {key}: not a switch of AgentConfig, PlannerConfig or "
                             "the world")
    config = replace(config, **{k: False for k in off if k in agent_keys},
                     planner=replace(config.planner,
                                     **{k: False for k in off if k in planner_keys}))
    return config, "stall_guard" not in off


def watch_contacts(world: SimWorld, names: dict[int, str], touched: set[tuple[str, str]]
                   ) -> None:
    """After every physics step, add (robot body, object name) to `touched` for each contact
    between a robot geom and an object's geom (mujoco.mj_step wrapped for this process)."""
    model = world.model
    labels = world.geom_labels[:-1]
    static = {0, *(model.geom_bodyid[g] for g in range(model.ngeom)
                   if model.body_rootid[model.geom_bodyid[g]] == 0
                   and model.body_jntnum[model.geom_bodyid[g]] == 0)}
    robot = np.array([labels[g] == 0 and model.geom_bodyid[g] not in static
                      for g in range(model.ngeom)])
    step = mujoco.mj_step

    def stepped(m, d, *rest):
        step(m, d, *rest)
        if d.ncon:
            pairs = d.contact.geom[:d.ncon]
            for a, b in pairs:
                for r, o in ((a, b), (b, a)):
                    if robot[r] and labels[o] > 0:
                        touched.add((mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY,
                                                       int(model.geom_bodyid[r])) or "?",
                                     names[int(labels[o])]))

    mujoco.mj_step = stepped


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scene")
    parser.add_argument("agent")
    parser.add_argument("seed", type=int)
    parser.add_argument("--off", nargs="*", default=[], metavar="SWITCH")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="a setting (cluttersearch config), repeatable")
    parser.add_argument("--notes", action="store_true",
                        help="also print the planner's notes of each decision (why candidates "
                        "were dropped)")
    parser.add_argument("--contacts", action="store_true",
                        help="also say which robot bodies touched which objects in each "
                        "segment (slower: every physics step's contacts are read)")
    args = parser.parse_args()
    scene = load_scene(find_scene(args.scene))
    config, guard = config_without(args.off)
    config = with_settings(config, parse_assignments(args.set), "--set")
    if scene.target.hue_range is not None:
        from cluttersearch.world.playable import scene_detector

        config = replace(config, detector=scene_detector(scene, config.detector))
    world_rng, agent_rng = episode_rngs(args.seed)
    with SimWorld(scene, world_rng, stall_guard=guard, execution=config.execution) as world:
        agent = make_agent(args.agent, scene.workspace, world.robot, config, world.target_shape())
        names = {o.label: o.name for o in world.object_states()}
        follow = world.follow
        touched: set[tuple[str, str]] = set()
        if args.contacts:
            watch_contacts(world, names, touched)

        def traced(arm: str, segment):
            before = {o.label: o.position.copy() for o in world.object_states()}
            stalled = follow(arm, segment)
            idx = world._arms[arm]
            lag = float(np.max(np.abs(world.data.qpos[idx.qadr] - world.data.ctrl[idx.act])))
            moved = {names[o.label]: round(float(np.linalg.norm(o.position - before[o.label])), 3)
                     for o in world.object_states()
                     if np.linalg.norm(o.position - before[o.label]) > MOVED}
            target = world.target_state()
            flag = "  STALLED" if stalled else ""
            print(f"    {segment.label:14s} lag {lag:.3f} rad{flag}; moved {moved or '-'}"
                  + (f"; target now {np.round(target.position, 3).tolist()}"
                     if target.name in moved else "")
                  + (f"; touched {sorted(touched)}" if touched else ""))
            touched.clear()
            return stalled

        world.follow = traced

        def on_decision(decision, observation):
            a = decision.action
            t = world.target_state().position
            print(f"action {len(record['steps']) + 1}: "
                  + ("none" if a is None else f"{a.primitive} object {a.object_label}"
                     f"{' (target)' if a is not None and a.is_target else ''}")
                  + f" - {decision.plan.reason}; target at {np.round(t, 3).tolist()}, "
                  f"{'seen' if decision.belief.target_label else 'not seen'}")
            if args.notes:
                for note in decision.plan.notes:
                    print(f"    note: {note}")

        record = {"scene": scene.name}
        record = run_episode(world, agent, SimReferee(world, 0.10), agent_rng,
                             scene.max_actions, record, on_decision=on_decision)
        print(f"success {record['success']} after {record['actions']} actions; failure "
              f"{record['failure']}; stall guard cut short {world.stalls or 'nothing'}")


if __name__ == "__main__":
    main()
