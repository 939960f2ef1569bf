"""The belief in the field's formats: PLY clouds read back, and an OctoMap .bt that
pyoctomap (OctoMap's own reader) reads back with the same occupied and free voxels."""

from __future__ import annotations

import numpy as np
import pytest

from cluttersearch.cli import main
from cluttersearch.mapping.export import belief_clouds, read_ply, save_belief, write_octomap
from tests.planning.test_selection_and_reward import two_boxes


def test_ply_clouds_hold_every_occupied_voxel_with_its_object_and_kind(tmp_path):
    obs, belief, shadows = two_boxes()
    belief.completed[tuple(belief.object_voxels[1][:5].T)] = True
    paths = save_belief(tmp_path, 0, belief, shadows, {1: 7, 2: 9}, octomap=False)
    assert [p.name for p in paths] == ["step000-belief.ply", "step000-shadows.ply"]
    points, fields = read_ply(paths[0])
    occupied = np.argwhere(belief.occupied)
    assert len(points) == len(occupied)
    np.testing.assert_allclose(points, belief.grid.centers(occupied), atol=1e-5)
    assert set(fields["object_id"]) <= {0, 7, 9} and {7, 9} <= set(fields["object_id"])
    assert np.count_nonzero(fields["kind"] == 1) == 5
    shadow_points, shadow_fields = read_ply(paths[1])
    assert len(shadow_points) == len(shadows.voxels) > 0
    assert set(shadow_fields["occluder_id"]) <= {0, 7, 9}
    assert belief_clouds(belief)["belief"][1]["object_id"].max() == 2  # labels by default


def _same_voxels(tree, belief) -> None:
    """The tree holds the belief's occupied and free voxels (a sample) and no unknown one."""
    grid = belief.grid
    for mask, occupied in ((belief.occupied, True), (belief.free, False)):
        centres = grid.centers(np.argwhere(mask))
        sample = centres[np.random.default_rng(0).choice(len(centres), 200, replace=False)]
        for point in sample:
            node = tree.search(point)
            assert node is not None and tree.isNodeOccupied(node) == occupied
    unknown = grid.centers(np.argwhere(belief.unknown)[:50])
    assert all(tree.search(p) is None for p in unknown)


def test_the_octomap_file_reads_back_with_the_same_voxels(tmp_path):
    pyoctomap = pytest.importorskip("pyoctomap", reason="OctoMap files need pyoctomap "
                                    "(the [bench] extra)")
    obs, belief, _ = two_boxes()
    path = write_octomap(tmp_path / "belief.bt", belief)
    tree = pyoctomap.OcTree(0.1)
    assert tree.readBinary(str(path)) and tree.getResolution() == pytest.approx(0.01)
    _same_voxels(tree, belief)


def test_the_octomap_message_is_the_file_without_its_header_and_reads_back(tmp_path):
    pytest.importorskip("pyoctomap", reason="OctoMap messages need pyoctomap (the [bench] "
                        "extra)")
    from cluttersearch.mapping.export import octomap_message, read_octomap_message

    obs, belief, _ = two_boxes()
    message = octomap_message(belief, "world")
    assert (message.binary, message.id, message.frame_id) == (True, "OcTree", "world")
    assert message.resolution == pytest.approx(0.01)
    raw = write_octomap(tmp_path / "belief.bt", belief).read_bytes()
    assert raw.endswith(b"\ndata\n" + message.data) and len(message.data) > 100
    tree = read_octomap_message(message)
    assert tree.getResolution() == pytest.approx(0.01)
    _same_voxels(tree, belief)
    with pytest.raises(ValueError, match="binary"):
        read_octomap_message(type(message)(False, "OcTree", 0.01, b"", "world"))


def test_run_save_belief_writes_every_step(tmp_path):
    out = tmp_path / "run"
    assert main(["run", "--scene", "C1", "--seed", "0", "--out", str(out),
                 "--save-belief", str(tmp_path / "belief")]) == 0
    import json

    steps = json.loads((out / "episode.json").read_text())["actions"]
    plys = sorted(p.name for p in (tmp_path / "belief").glob("*-belief.ply"))
    assert len(plys) == steps and plys[0] == "step000-belief.ply"
    assert (tmp_path / "belief" / "step000-shadows.ply").exists()


def test_point_cloud2_lays_out_points_as_ros_does():
    import struct

    from cluttersearch.mapping.export import (
        POINTFIELD_FLOAT32,
        POINTFIELD_INT32,
        point_cloud2,
        read_point_cloud2,
    )

    points = np.array([[0.1, -0.2, 0.05], [0.3, 0.25, 0.0]])
    ids, kinds = np.array([4, 9]), np.array([0, 2])
    cloud = point_cloud2(points, {"object_id": ids, "kind": kinds}, "table")
    assert (cloud.frame_id, cloud.height, cloud.width, cloud.point_step) == ("table", 1, 2, 20)
    assert [(f.name, f.offset, f.datatype) for f in cloud.fields] == [
        ("x", 0, POINTFIELD_FLOAT32), ("y", 4, POINTFIELD_FLOAT32), ("z", 8, POINTFIELD_FLOAT32),
        ("object_id", 12, POINTFIELD_INT32), ("kind", 16, POINTFIELD_INT32)]
    # byte for byte what struct packs, little-endian: three float32 then two int32 per point
    expected = b"".join(struct.pack("<fffii", *p, int(i), int(k))
                        for p, i, k in zip(points, ids, kinds, strict=True))
    assert cloud.data == expected and cloud.row_step == 40 and not cloud.is_bigendian
    back, fields = read_point_cloud2(cloud)
    assert np.allclose(back, points, atol=1e-7)
    assert fields["object_id"].tolist() == [4, 9] and fields["kind"].tolist() == [0, 2]
    empty = point_cloud2(np.zeros((0, 3)), {"kind": np.zeros(0)}, "table")
    assert empty.width == 0 and empty.data == b""


def test_a_truncated_or_overlong_octomap_stream_is_refused():
    from cluttersearch.mapping.export import binary_tree_size

    root_with_one_inner_child = bytes([0b11, 0]) + bytes([0b01, 0b10])  # then 2 leaves
    assert binary_tree_size(root_with_one_inner_child) == 4
    with pytest.raises(ValueError, match="ends inside a node"):
        binary_tree_size(root_with_one_inner_child[:3])
    with pytest.raises(ValueError, match="runs 2 bytes past"):
        binary_tree_size(root_with_one_inner_child + b"\0\0")
