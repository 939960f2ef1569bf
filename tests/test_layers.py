"""The import layers, as contracts: the belief, perception and planning stages import without
MuJoCo (the simulator and the robot's MuJoCo model are one backend, loaded when a robot or a
world is built), so a real robot or another simulator can use them."""

from __future__ import annotations

import subprocess
import sys
import textwrap

# Packages whose every module must import with MuJoCo absent, and the modules that are the
# MuJoCo backend (or offline tools that build simulated scenes) and may need it.
WITHOUT_MUJOCO = ("perception", "mapping", "memory", "planning", "completion", "robot",
                  "sensing")
BACKEND = {"sensing.render": "the camera renders with MuJoCo",
           "completion.scenes": "offline: synthesises training scenes in the simulator"}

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


def test_the_backend_modules_do_need_mujoco():
    """The contract is not vacuous: blocking MuJoCo does fail the modules named backend."""
    script = (f"PACKAGES = {('sensing',)!r}\nSKIP = []\n" + SCRIPT)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         check=True)
    assert "sensing.render" in out.stdout
