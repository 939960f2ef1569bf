"""The import layers, as contracts: the belief, perception and planning stages import without
MuJoCo (the simulator and the robot's MuJoCo model are one backend, loaded when a robot or a
world is built), so a real robot or another simulator can use them; and no import cycle joins
the package's units; the run-time never imports the offline tools."""

from __future__ import annotations

import subprocess
import sys
import textwrap

# Packages whose every module must import with MuJoCo absent, and the modules that are the
# MuJoCo backend (or offline tools that build simulated scenes) and may need it.
WITHOUT_MUJOCO = ("perception", "mapping", "memory", "planning", "completion", "robot",
                  "sensing")
BACKEND = {"sensing.render": "the camera renders with MuJoCo"}
# The offline package (the completion network's data, training, evaluation, shipping) and
# the only units that may import it: the command line and `reproduce`, which rebuilds it all.
OFFLINE = "cluttersearch.training"
MAY_IMPORT_OFFLINE = {"cluttersearch.cli", "cluttersearch.experiments"}

SCRIPT = textwrap.dedent("""
    import importlib, json, pkgutil, sys

    class NoMujoco:
        def find_spec(self, name, path=None, target=None):
            if name == "mujoco" or name.startswith("mujoco."):
                raise ImportError("mujoco is blocked")

    sys.meta_path.insert(0, NoMujoco())
    failed = {}
    for package in PACKAGES:
        pkg = importlib.import_module("cluttersearch." + package)
        for info in pkgutil.iter_modules(pkg.__path__):
            name = package + "." + info.name
            if name in SKIP:
                continue
            try:
                importlib.import_module("cluttersearch." + name)
            except ImportError as error:
                failed[name] = str(error)
    print(json.dumps(failed))
""")


def test_the_stages_import_without_mujoco():
    script = f"PACKAGES = {WITHOUT_MUJOCO!r}\nSKIP = {sorted(BACKEND)!r}\n" + SCRIPT
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "{}", f"modules that need MuJoCo to import: {out.stdout}"


def test_a_planner_plans_on_the_robots_data_without_mujoco():
    """Not only imports: the robot's kinematics, collision spheres and an ActionPlanner are
    built, and IK solved, from the robot model's own data with MuJoCo blocked."""
    script = textwrap.dedent("""
        import sys
        sys.modules["mujoco"] = None
        from cluttersearch.planning.planner import ActionPlanner, PlannerConfig
        from cluttersearch.robot.model import dual_iiwa7
        from cluttersearch.world.scene import Workspace
        planner = ActionPlanner(dual_iiwa7(), Workspace(), PlannerConfig())
        arm = planner.arms[0]
        q = arm.arm.parked_q
        print(arm.kin.solve(arm.kin.tool_pose(q), q).ok, arm.spheres.at(q).shape[1])
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == ["True", "4"]


def test_the_backend_modules_do_need_mujoco():
    """The contract is not vacuous: blocking MuJoCo does fail the modules named backend."""
    script = (f"PACKAGES = {('sensing',)!r}\nSKIP = []\n" + SCRIPT)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         check=True)
    assert "sensing.render" in out.stdout


def _imports_between_units() -> dict[str, set[str]]:
    """Every `cluttersearch` import in the package's source, at module level or inside a
    function, as a graph between its top-level units (`cluttersearch.agent`, ...)."""
    import ast
    from pathlib import Path

    import cluttersearch

    root = Path(cluttersearch.__file__).parent
    graph: dict[str, set[str]] = {}
    for path in root.rglob("*.py"):
        parts = ["cluttersearch", *path.relative_to(root).with_suffix("").parts]
        package = parts if path.name == "__init__.py" else parts[:-1]
        if parts[-1] == "__init__":
            parts = parts[:-1]
        unit = ".".join(parts[:2])
        for node in ast.walk(ast.parse(path.read_text())):
            targets = []
            if isinstance(node, ast.ImportFrom) and node.level:
                base = package[:len(package) - (node.level - 1)]
                targets.append(".".join(base + ([node.module] if node.module else [])))
            elif isinstance(node, ast.ImportFrom) and node.module:
                targets.append(node.module)
            elif isinstance(node, ast.Import):
                targets += [alias.name for alias in node.names]
            for target in targets:
                other = ".".join(target.split(".")[:2])
                if target.startswith("cluttersearch.") and other != unit:
                    graph.setdefault(unit, set()).add(other)
    return graph


def test_no_import_cycle_between_the_packages_units():
    graph = _imports_between_units()
    assert "cluttersearch.planning" in graph["cluttersearch.agent"]  # the graph is read

    def reaches(start: str, goal: str, seen: set[str]) -> bool:
        for nxt in graph.get(start, ()):
            if nxt == goal or (nxt not in seen and reaches(nxt, goal, seen | {nxt})):
                return True
        return False

    cycles = sorted(u for u in graph if reaches(u, u, {u}))
    assert not cycles, f"units on an import cycle: {cycles}"


def test_the_run_time_never_imports_the_offline_tools():
    graph = _imports_between_units()
    assert OFFLINE in graph["cluttersearch.cli"]  # the graph sees the imports that exist
    users = sorted(u for u, targets in graph.items()
                   if OFFLINE in targets and u not in MAY_IMPORT_OFFLINE)
    assert not users, f"run-time units that import {OFFLINE}: {users}"
