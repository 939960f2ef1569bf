"""The belief in the field's formats: PLY point clouds and an OctoMap `.bt` file.

- `write_ply`: ASCII PLY (x, y, z metres, table frame, one vertex per voxel centre) with an
  integer property per field; `belief_clouds` gives the two clouds a step writes: the
  occupied voxels with their object id and kind (0 seen in this frame, 1 completed by the
  network, 2 remembered), and the shadow (hidden) voxels with the object blamed for each.
  Any point-cloud tool reads them (CloudCompare, Open3D, meshlab, PCL).
- `write_octomap`: the belief's occupied and free voxels as an OctoMap OcTree at the
  belief's voxel size, written with OctoMap's own `writeBinary` through pyoctomap (the
  `bench` extra: pip install 'cluttersearch[bench]'); octovis, ROS's octomap_server and
  pyoctomap read it back. Unknown voxels are simply absent, as in OctoMap.
- `save_belief`: both for one step into a folder (`run --save-belief DIR`).
- `point_cloud2`: a cloud laid out as ROS's `sensor_msgs/PointCloud2` (x, y, z float32,
  each field int32, little-endian, one row), as the plain values of the message's fields, so
  that a ROS 2 node publishes it without conversion (examples/ros2/ros2_world.py) and RViz
  shows it; `read_point_cloud2` reads one back.
- `octomap_message`: the OcTree of `write_octomap` as the fields of ROS's
  `octomap_msgs/Octomap` (binary, id, resolution, data: OctoMap's `writeBinaryData` stream,
  the `.bt` file after its header, as octomap_msgs' `binaryMapToMsg` fills it), so that
  RViz's octomap plugin and octomap_server take it; `read_octomap_message` rebuilds the tree.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .belief import Belief
from .shadows import Shadows

KINDS = {"seen": 0, "completed": 1, "remembered": 2}


BT_HEADER_END = b"\ndata\n"  # the last line of a .bt file's header, before its tree


class MissingExtra(ImportError):
    """pyoctomap is not installed; the message names the extra."""


def write_ply(path: str | Path, points: np.ndarray, fields: dict[str, np.ndarray]) -> Path:
    """ASCII PLY of (N, 3) points (metres) with one int property per field ((N,) each)."""
    path = Path(path)
    points = np.asarray(points, np.float64).reshape(-1, 3)
    header = ["ply", "format ascii 1.0", f"element vertex {len(points)}",
              "property float x", "property float y", "property float z",
              *[f"property int {name}" for name in fields], "end_header"]
    columns = [points] + [np.asarray(v, np.int64).reshape(-1, 1) for v in fields.values()]
    table = np.hstack(columns) if len(points) else np.zeros((0, 3 + len(fields)))
    fmt = ["%.5f"] * 3 + ["%d"] * len(fields)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w") as out:
        out.write("\n".join(header) + "\n")
        np.savetxt(out, table, fmt=fmt)
    return path


def read_ply(path: str | Path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """(points (N, 3), fields) of a file `write_ply` wrote."""
    lines = Path(path).read_text().splitlines()
    end = lines.index("end_header")
    names = [line.split()[-1] for line in lines[:end] if line.startswith("property")]
    data = np.loadtxt(lines[end + 1:], ndmin=2) if end + 1 < len(lines) else np.zeros(
        (0, len(names)))
    return data[:, :3], {n: data[:, 3 + i].astype(np.int64) for i, n in enumerate(names[3:])}


def belief_clouds(belief: Belief, shadows: Shadows | None = None,
                  object_ids: dict[int, int] | None = None
                  ) -> dict[str, tuple[np.ndarray, dict[str, np.ndarray]]]:
    """name -> (points, fields): "belief" (occupied voxels: object_id, kind) and "shadows"
    (hidden voxels: occluder_id). object_ids: belief label -> object id (identity across
    the episode; default the labels)."""
    grid = belief.grid
    occupied = np.argwhere(belief.occupied)
    labels = belief.labels[tuple(occupied.T)] if len(occupied) else np.zeros(0, np.int64)
    ids = object_ids or {}
    to_id = np.vectorize(lambda k: ids.get(int(k), int(k)), otypes=[np.int64])
    kind = np.full(len(occupied), KINDS["seen"], np.int64)
    if len(occupied):
        kind[belief.remembered[tuple(occupied.T)]] = KINDS["remembered"]
        kind[belief.completed[tuple(occupied.T)]] = KINDS["completed"]
    out = {"belief": (grid.centers(occupied),
                      {"object_id": to_id(labels) if len(labels) else labels, "kind": kind})}
    if shadows is not None:
        blamed = shadows.occluders.astype(np.int64)
        out["shadows"] = (grid.centers(shadows.voxels),
                          {"occluder_id": to_id(blamed) if len(blamed) else blamed})
    return out


def write_octomap(path: str | Path, belief: Belief) -> Path:
    """The belief's occupied and free voxels as an OctoMap .bt (module docstring)."""
    try:
        import pyoctomap
    except ImportError as exc:
        raise MissingExtra("OctoMap files need pyoctomap: pip install 'cluttersearch[bench]'"
                           ) from exc
    grid = belief.grid
    tree = pyoctomap.OcTree(float(grid.voxel_size))
    free = grid.centers(np.argwhere(belief.free))
    occupied = grid.centers(np.argwhere(belief.occupied))
    if len(free):
        tree.updateNodes(np.ascontiguousarray(free), False)
    if len(occupied):
        tree.updateNodes(np.ascontiguousarray(occupied), True)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if not tree.writeBinary(str(path)):
        raise OSError(f"{path}: OctoMap could not write it")
    return path


def save_belief(folder: str | Path, step: int, belief: Belief, shadows: Shadows | None = None,
                object_ids: dict[int, int] | None = None, octomap: bool = True) -> list[Path]:
    """FOLDER/stepNNN-belief.ply, -shadows.ply and (octomap) -belief.bt; the paths written."""
    folder = Path(folder)
    written = [write_ply(folder / f"step{step:03d}-{name}.ply", points, fields)
               for name, (points, fields) in belief_clouds(belief, shadows, object_ids).items()]
    if octomap:
        written.append(write_octomap(folder / f"step{step:03d}-belief.bt", belief))
    return written


POINTFIELD_FLOAT32 = 7  # sensor_msgs/PointField datatypes
POINTFIELD_INT32 = 5


@dataclass(frozen=True)
class CloudField:
    """One sensor_msgs/PointField: name, byte offset in a point, datatype, count."""

    name: str
    offset: int
    datatype: int
    count: int = 1


@dataclass(frozen=True)
class Cloud:
    """The values of a sensor_msgs/PointCloud2 (header.frame_id as frame_id; height 1)."""

    frame_id: str
    width: int
    fields: tuple[CloudField, ...]
    point_step: int
    data: bytes
    height: int = 1
    is_bigendian: bool = False
    is_dense: bool = True

    @property
    def row_step(self) -> int:
        return self.point_step * self.width


def point_cloud2(points: np.ndarray, fields: dict[str, np.ndarray], frame_id: str) -> Cloud:
    """(N, 3) points (metres, in frame_id) and (N,) int fields -> a PointCloud2's values."""
    points = np.asarray(points, np.float64).reshape(-1, 3)
    names = ["x", "y", "z", *fields]
    dtype = np.dtype({"names": names,
                      "formats": ["<f4"] * 3 + ["<i4"] * len(fields)})
    table = np.zeros(len(points), dtype)
    for axis, name in enumerate("xyz"):
        table[name] = points[:, axis]
    for name, values in fields.items():
        table[name] = np.asarray(values, np.int64).reshape(-1)
    layout = tuple(CloudField(n, dtype.fields[n][1],
                              POINTFIELD_FLOAT32 if i < 3 else POINTFIELD_INT32)
                   for i, n in enumerate(names))
    return Cloud(frame_id, len(points), layout, dtype.itemsize, table.tobytes())


def read_point_cloud2(cloud) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """(points (N, 3) float64, {field: (N,) int64}) of a Cloud, or of a sensor_msgs/
    PointCloud2 with float32 x, y, z and int32 fields (little-endian)."""
    kinds = {POINTFIELD_FLOAT32: "<f4", POINTFIELD_INT32: "<i4"}
    dtype = np.dtype({"names": [f.name for f in cloud.fields],
                      "formats": [kinds[f.datatype] for f in cloud.fields],
                      "offsets": [f.offset for f in cloud.fields],
                      "itemsize": cloud.point_step})
    table = np.frombuffer(bytes(cloud.data), dtype, count=cloud.width * cloud.height)
    points = np.stack([table[a].astype(np.float64) for a in "xyz"], axis=1)
    return points, {f.name: table[f.name].astype(np.int64) for f in cloud.fields
                    if f.name not in ("x", "y", "z")}


@dataclass(frozen=True)
class OctomapMessage:
    """The fields of octomap_msgs/Octomap: binary (True: occupied or free per node, as
    writeBinary stores them), id ("OcTree"), resolution (metres), data (bytes of
    writeBinaryData); frame_id for the header."""

    binary: bool
    id: str
    resolution: float
    data: bytes
    frame_id: str


def octomap_message(belief: Belief, frame_id: str) -> OctomapMessage:
    """The belief's OcTree (write_octomap's) as an octomap_msgs/Octomap (module docstring);
    MissingExtra without pyoctomap. The tree passes through a file in a temporary folder,
    removed before this returns (pyoctomap writes trees only to files)."""
    import tempfile

    with tempfile.TemporaryDirectory(prefix="cluttersearch-octomap-") as folder:
        raw = write_octomap(Path(folder) / "belief.bt", belief).read_bytes()
    header, sep, data = raw.partition(BT_HEADER_END)
    if not sep or not header.startswith(b"# Octomap OcTree binary file"):
        raise ValueError("OctoMap wrote a .bt file without its header")
    fields = dict(line.split(" ", 1) for line in header.decode("ascii").splitlines()
                  if line and not line.startswith("#"))
    return OctomapMessage(True, fields["id"], float(fields["res"]), data, frame_id)


def read_octomap_message(message):
    """A pyoctomap.OcTree from an octomap_msgs/Octomap with binary data (or an
    OctomapMessage); ValueError for a full-probability (non-binary) map."""
    import tempfile

    try:
        import pyoctomap
    except ImportError as exc:
        raise MissingExtra("OctoMap messages need pyoctomap: pip install "
                           "'cluttersearch[bench]'") from exc
    if not message.binary:
        raise ValueError("only binary octomap messages (writeBinary's) can be read here")
    size = binary_tree_size(bytes(message.data))  # OctoMap checks the header's count
    header = (f"# Octomap OcTree binary file\nid {message.id}\nsize {size}\n"
              f"res {message.resolution}\ndata\n").encode("ascii")
    tree = pyoctomap.OcTree(float(message.resolution))
    with tempfile.TemporaryDirectory(prefix="cluttersearch-octomap-") as folder:
        path = Path(folder) / "message.bt"
        path.write_bytes(header + bytes(message.data))
        if not tree.readBinary(str(path)):
            raise ValueError("not an OctoMap tree (OctoMap could not read the message's data)")
    return tree


def binary_tree_size(data: bytes) -> int:
    """The number of nodes of an OctoMap binary stream (writeBinaryData's: per inner node,
    depth first, two bytes of 2-bit child codes, children 0-3 then 4-7, each 0 unknown, 1
    occupied leaf, 2 free leaf, 3 inner); ValueError when the stream ends early or runs on."""
    count, offset = 1, 0  # the root
    stack = [1]  # inner nodes whose bytes are still due
    while stack:
        stack.pop()
        if offset + 2 > len(data):
            raise ValueError("octomap data ends inside a node")
        bits = data[offset] | (data[offset + 1] << 8)
        offset += 2
        codes = [(bits >> (2 * i)) & 3 for i in range(8)]
        count += sum(code != 0 for code in codes)
        stack += [1] * sum(code == 3 for code in codes)
    if offset != len(data):
        raise ValueError(f"octomap data runs {len(data) - offset} bytes past its tree")
    return count
