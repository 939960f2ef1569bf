"""Catalogue shapes and mesh objects: closed, in the reference frame, with convex parts."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from cluttersearch.world.meshes import MeshLoadError, load_mesh_object
from cluttersearch.world.scene import SHAPE_KEYS
from cluttersearch.world.shapes import build_shape

PARAMS = {
    "box": {"size": (0.1, 0.2, 0.3)},
    "cylinder": {"radius": 0.05, "height": 0.1},
    "sphere": {"radius": 0.04},
    "capsule": {"radius": 0.03, "length": 0.15},
    "bottle": {"radius": 0.04, "height": 0.2, "neck_radius": 0.015, "neck_height": 0.05},
    "mug": {"radius": 0.04, "height": 0.09, "handle": True},
    "bowl": {"radius": 0.08, "height": 0.05},
    "pitcher": {"radius": 0.07, "height": 0.22, "handle": True},
    "superquadric": {"size": (0.05, 0.04, 0.03), "exponents": (0.5, 1.0)},
}


def test_every_catalogue_shape_is_covered():
    assert set(PARAMS) == set(SHAPE_KEYS)


@pytest.mark.parametrize("shape", sorted(PARAMS))
def test_shape_is_closed_and_rests_on_origin(shape):
    built = build_shape(shape, PARAMS[shape])
    assert built.mesh.is_watertight
    lo, hi = built.mesh.bounds
    assert lo[2] == pytest.approx(0.0, abs=1e-6)
    assert (lo[:2] + hi[:2]) == pytest.approx([0.0, 0.0], abs=1e-6)
    assert all(trimesh.convex.is_convex(p) for p in built.convex_parts)
    parts_volume = sum(p.volume for p in built.convex_parts)
    assert parts_volume == pytest.approx(built.mesh.volume, rel=0.15)


def test_box_volume_is_exact():
    built = build_shape("box", {"size": (0.1, 0.2, 0.3)})
    assert built.mesh.volume == pytest.approx(0.006)


def test_ycb_mesh_loads_in_reference_frame():
    mesh = load_mesh_object("ycb:054_softball", None)
    lo, hi = mesh.mesh.bounds
    assert lo[2] == pytest.approx(0.0, abs=1e-6)
    assert hi - lo == pytest.approx([0.095, 0.095, 0.095], abs=0.003)
    assert len(mesh.convex_parts) == 1  # a ball is its own hull


def test_unknown_ycb_name_is_a_clear_error():
    with pytest.raises(MeshLoadError, match="no YCB model named"):
        load_mesh_object("ycb:999_unicorn", None)


def test_pybullet_folder_uses_its_vhacd_parts(shared_ycb):
    mesh = load_mesh_object("YcbScissors", shared_ycb / "YcbScissors")
    assert len(mesh.convex_parts) == 14
    banana = load_mesh_object("YcbBanana", shared_ycb / "YcbBanana")
    assert len(banana.convex_parts) == 6


def test_folder_without_collision_file_is_an_error(tmp_path):
    with pytest.raises(MeshLoadError, match="collision_vhacd.obj"):
        load_mesh_object("x", tmp_path)


def test_corrupt_mesh_file_is_an_error(tmp_path):
    path = tmp_path / "broken.obj"
    path.write_text("this is not an obj file\n")
    with pytest.raises(MeshLoadError, match="broken.obj"):
        load_mesh_object("broken.obj", path)


def test_nonconvex_mesh_is_decomposed_and_cached(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    mug = build_shape("mug", PARAMS["mug"]).mesh
    path = tmp_path / "mug.stl"
    mug.export(path)
    first = load_mesh_object("mug.stl", path)
    assert len(first.convex_parts) > 1
    cached = list((tmp_path / "cluttersearch" / "convex").glob("*.npz"))
    assert len(cached) == 1
    second = load_mesh_object("mug.stl", path)
    assert len(second.convex_parts) == len(first.convex_parts)
    assert np.allclose(second.convex_parts[0].bounds, first.convex_parts[0].bounds)


def reference_voxel_count(shape: str, params: dict, res: float) -> float:
    """Expected voxel count from the analytic volume of primitives (reference)."""
    if shape == "box":
        return np.prod(params["size"]) / res**3
    if shape == "cylinder":
        return np.pi * params["radius"] ** 2 * params["height"] / res**3
    if shape == "sphere":
        return 4 / 3 * np.pi * params["radius"] ** 3 / res**3
    raise ValueError(shape)


@pytest.mark.parametrize("shape", ["box", "cylinder", "sphere"])
def test_voxelisation_matches_known_volume(shape):
    from cluttersearch.mapping.grid import VoxelGrid
    from cluttersearch.world.voxelize import voxelize_solid

    res = 0.005
    built = build_shape(shape, PARAMS[shape])
    grid = VoxelGrid.over_box((-0.2, -0.2, -0.01), (0.2, 0.2, 0.35), res)
    pose = np.eye(4)
    pose[:3, 3] = (0.0123, -0.0071, 0.0)
    voxels = voxelize_solid(built.mesh, pose, grid)
    assert len(voxels) == pytest.approx(reference_voxel_count(shape, PARAMS[shape], res),
                                        rel=0.06)
    centres = grid.centers(voxels)
    assert centres[:, 2].min() > 0.0


@pytest.mark.parametrize("shape", sorted(PARAMS))
def test_every_shape_voxelises_to_its_volume(shape):
    from cluttersearch.mapping.grid import VoxelGrid
    from cluttersearch.world.voxelize import voxelize_solid

    res = 0.004
    built = build_shape(shape, PARAMS[shape])
    grid = VoxelGrid.over_box((-0.2, -0.2, -0.01), (0.2, 0.2, 0.35), res)
    voxels = voxelize_solid(built.mesh, np.eye(4), grid)
    assert len(voxels) * res**3 == pytest.approx(built.mesh.volume, rel=0.25)


def test_a_flat_mesh_is_a_clear_error(tmp_path):
    """One planar triangle, tilted so that every axis spans more than a millimetre: qhull
    cannot hull it; the loader says the mesh is degenerate."""
    import trimesh

    from cluttersearch.world.meshes import MeshLoadError, load_mesh_object

    tri = trimesh.Trimesh(vertices=[[0, 0, 0], [0.1, 0.0, 0.05], [0.0, 0.1, 0.05]],
                          faces=[[0, 1, 2]], process=False)
    path = tmp_path / "flat.stl"
    tri.export(path)
    with pytest.raises(MeshLoadError, match="degenerate mesh"):
        load_mesh_object(str(path), path)
