"""Loaded mesh objects and the truth's inside points are kept per process: a second load
gives an equal, independent copy, and a changed file is read again."""

from __future__ import annotations

import os

import numpy as np
import trimesh

from cluttersearch.world import meshes
from cluttersearch.world.sim import points_inside


def _write_box(path, extents):
    trimesh.creation.box(extents=extents).export(path)


def test_a_second_load_is_an_equal_independent_copy(tmp_path):
    path = tmp_path / "box.obj"
    _write_box(path, (0.05, 0.04, 0.03))
    first = meshes.load_mesh_object("box.obj", path)
    first.mesh.apply_translation([1.0, 0.0, 0.0])  # a caller's change stays its own
    second = meshes.load_mesh_object("box.obj", path)
    assert np.allclose(second.mesh.bounds, [[-0.025, -0.02, 0.0], [0.025, 0.02, 0.03]])
    assert second.mesh is not first.mesh
    scaled = meshes.load_mesh_object("box.obj", path, (2.0, 1.0, 1.0))
    assert np.isclose(scaled.mesh.extents[0], 0.1)


def test_a_changed_file_is_read_again(tmp_path):
    path = tmp_path / "box.obj"
    _write_box(path, (0.05, 0.04, 0.03))
    assert np.isclose(meshes.load_mesh_object("box.obj", path).mesh.extents[2], 0.03)
    _write_box(path, (0.05, 0.04, 0.07))
    stat = path.stat()
    os.utime(path, ns=(stat.st_atime_ns, stat.st_mtime_ns + 10**9))  # a later modification
    assert np.isclose(meshes.load_mesh_object("box.obj", path).mesh.extents[2], 0.07)


def test_inside_points_are_kept_and_copied():
    mesh = trimesh.creation.box(extents=(0.04, 0.03, 0.02))
    points = points_inside(mesh)
    assert len(points) == 8 * 6 * 4  # a 5 mm grid inside 4 x 3 x 2 cm
    points[:] = 0.0
    again = points_inside(mesh)
    assert np.all(np.abs(again).max(0) > 0.005)
