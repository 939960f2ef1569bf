"""`pip install .` (not only -e) carries everything `cluttersearch demo` needs: the built-in
scenes and the shipped completion weights are package data."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_a_plain_install_finds_the_builtin_scenes_and_weights(tmp_path):
    try:
        import setuptools  # noqa: F401
    except ImportError:
        pytest.skip("setuptools is not installed: cannot build the package without network")
    listed = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"],
                            capture_output=True, text=True, cwd=ROOT)
    if listed.returncode != 0:
        pytest.skip("not a git checkout: cannot tell the project's files from build leftovers")
    source = tmp_path / "source"  # the working tree's files only: no stale build/ or egg-info
    for name in listed.stdout.splitlines():
        if (ROOT / name).is_file() and not (ROOT / name).is_symlink():
            (source / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, source / name)
    target = tmp_path / "site"
    build = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
         "--no-build-isolation", "--target", str(target), str(source)],
        capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert build.returncode == 0, build.stderr[-2000:]
    package = target / "cluttersearch"
    assert sorted(p.name for p in (package / "scenes").glob("*.toml")) == [
        "A.toml", "B.toml", "C1.toml", "C2.toml", "C3.toml", "D1.toml", "D2.toml", "D3.toml"]
    assert (package / "completion" / "weights" / "c_free_occluded.onnx").stat().st_size > 0
    probe = subprocess.run(
        [sys.executable, "-c", "from cluttersearch.world.scene import find_scene, load_scene; "
         "p = find_scene('D1'); print(p); print(load_scene(p).name)"],
        capture_output=True, text=True, timeout=120, cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": str(target)})
    assert probe.returncode == 0, probe.stderr[-2000:]
    path, name = probe.stdout.split()
    assert Path(path).is_relative_to(target) and name == "D1"
