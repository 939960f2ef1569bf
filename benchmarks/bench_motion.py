"""Approach-path planning: cluttersearch's seeded RRT-Connect against OMPL's RRTConnect on the
same problems and the same validity checker (robot spheres against a voxel wall).

    pip install -e '.[bench]'      # OMPL, for the reference
    python benchmarks/bench_motion.py [--trials 20]

Each problem is a start and a goal on either side of a 35 cm wall across the table; OMPL gets
a 1 s limit per solve and simplifies for up to 0.2 s (the settings this project used before).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from cluttersearch.robot import iiwa7
from cluttersearch.robot.collision import RobotSpheres
from cluttersearch.robot.kinematics import RobotKinematics
from cluttersearch.robot.model import single_iiwa7
from cluttersearch.robot.motion import JointSpacePlanner

ORIGIN = np.array([-0.4, -0.4, 0.0])


def problems() -> list[tuple[np.ndarray, np.ndarray]]:
    out = []
    for a, b in ((0.9, -0.9), (0.7, -0.7), (-1.1, 0.8)):  # both ends clear of the wall
        start, goal = iiwa7.READY_CONFIGURATION.copy(), iiwa7.READY_CONFIGURATION.copy()
        start[0], goal[0] = a, b
        out.append((start, goal))
    return out


def ompl_plan(planner: JointSpacePlanner, start, goal, valid) -> tuple[bool, float]:
    import ompl.base as ob
    import ompl.geometric as og
    import ompl.util as ou

    ou.setLogLevel(ou.LogLevel.LOG_ERROR)
    space = ob.RealVectorStateSpace(7)
    bounds = ob.RealVectorBounds(7)
    for i in range(7):
        bounds.setLow(i, float(planner.lower[i]))
        bounds.setHigh(i, float(planner.upper[i]))
    space.setBounds(bounds)
    setup = og.SimpleSetup(space)
    setup.setStateValidityChecker(lambda s: valid(np.array([s[i] for i in range(7)])))
    setup.getSpaceInformation().setStateValidityCheckingResolution(0.01)
    s, g = space.allocState(), space.allocState()
    for i in range(7):
        s[i], g[i] = float(start[i]), float(goal[i])
    setup.setStartAndGoalStates(s, g)
    setup.setPlanner(og.RRTConnect(setup.getSpaceInformation()))
    t = time.perf_counter()
    ok = bool(setup.solve(1.0)) and setup.haveExactSolutionPath()
    if ok:
        setup.simplifySolution(0.2)
    return ok, time.perf_counter() - t


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--trials", type=int, default=20)
    args = parser.parse_args()
    kin = RobotKinematics(single_iiwa7((0.5, 0.0, 0.0)).arm("arm"))  # the benchmark's one arm
    planner = JointSpacePlanner(RobotSpheres(kin), kin.lower, kin.upper)
    wall = np.zeros((80, 80, 60), np.uint8)
    wall[30:50, 10:70, 0:35] = 1

    def valid(q):
        return planner.config_valid(q, wall, ORIGIN, 0.01)

    try:
        import ompl  # noqa: F401
        have_ompl = True
    except ImportError:
        have_ompl = False
        print("OMPL is not installed (pip install -e '.[bench]'): cluttersearch's planner only")
    planner.plan(*problems()[0], wall, ORIGIN, 0.01, np.random.default_rng(0))  # warm-up
    for k, (start, goal) in enumerate(problems()):
        ours, ours_ok, ref, ref_ok = [], 0, [], 0
        for trial in range(args.trials):
            t = time.perf_counter()
            path, _ = planner.plan(start, goal, wall, ORIGIN, 0.01, np.random.default_rng(trial))
            ours.append(time.perf_counter() - t)
            ours_ok += path is not None
            if have_ompl:
                ok, seconds = ompl_plan(planner, start, goal, valid)
                ref.append(seconds)
                ref_ok += ok
        line = (f"problem {k}: cluttersearch RRT-Connect {ours_ok}/{args.trials} solved, median "
                f"{np.median(ours) * 1000:.0f} ms")
        if have_ompl:
            line += (f"; OMPL RRTConnect {ref_ok}/{args.trials}, median "
                     f"{np.median(ref) * 1000:.0f} ms; OMPL / ours = "
                     f"{np.median(ref) / np.median(ours):.1f}x")
        print(line)


if __name__ == "__main__":
    main()
