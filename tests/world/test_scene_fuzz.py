"""Property-based test of the scene parser: whatever a document holds, the parser returns a
scene or raises SceneError naming the file; no other exception escapes. The number of
documents per property is CLUTTERSEARCH_FUZZ_EXAMPLES (default 1000; 10000 for a long run)."""

from __future__ import annotations

import copy
import os

import pytest

hypothesis = pytest.importorskip("hypothesis", reason="the fuzz test needs hypothesis (the "
                                 "[test] extra)")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from cluttersearch.world.scene import SceneError, load_scene, parse_scene  # noqa: E402

EXAMPLES = int(os.environ.get("CLUTTERSEARCH_FUZZ_EXAMPLES", "1000"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow])

BASE = {
    "format": 1, "name": "fuzz",
    "workspace": {"x": [-0.4, 0.4], "y": [-0.6, 0.6], "z": [-0.02, 0.5]},
    "camera": {"position": [0.85, 0.0, 0.75], "look_at": [0.0, 0.0, 0.0],
               "resolution": [640, 480], "fov_y": 45.0, "depth_noise": "kinect"},
    "robot": {"model": "dual-iiwa7"},
    "jitter": {"position": 0.01, "yaw": 5.0},
    "target": {"shape": "sphere", "radius": 0.047, "color": [200, 225, 76],
               "position": [-0.05, 0.1]},
    "objects": [
        {"shape": "box", "size": [0.05, 0.08, 0.1], "color": [90, 90, 200],
         "position": [0.1, 0.1], "yaw": 10.0, "mass": 0.3},
        {"shape": "cylinder", "radius": 0.03, "height": 0.12, "position": [0.0, -0.2, 0.0]},
        {"mesh": "ycb:003_cracker_box", "scale": 1.0, "position": [-0.1, -0.1]},
    ],
}

scalars = st.one_of(
    st.integers(min_value=-10 ** 400, max_value=10 ** 400),
    st.integers(min_value=-1000, max_value=1000),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-2.0, max_value=2.0),
    st.text(max_size=300),
    st.sampled_from(["ycb:../../etc/passwd", "ycb:" + "a" * 300, "/dev/zero", "/", ".",
                     "../../outside", "x" * 300, "sphere", "box", "kinect", "iiwa7"]),
    st.booleans(),
)
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=3)),
    max_leaves=12)


def _paths(node, prefix=()):
    yield prefix
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _paths(value, (*prefix, key))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield from _paths(value, (*prefix, i))


PATHS = [p for p in _paths(BASE) if p]


@st.composite
def mutated(draw):
    doc = copy.deepcopy(BASE)
    for _ in range(draw(st.integers(1, 4))):
        path = draw(st.sampled_from(PATHS))
        parent = doc
        try:
            for key in path[:-1]:
                parent = parent[key]
            action = draw(st.sampled_from(["set", "set", "delete", "add"]))
            if action == "delete":
                del parent[path[-1]]
            elif action == "add" and isinstance(parent, dict):
                parent[draw(st.text(max_size=10))] = draw(values)
            else:
                parent[path[-1]] = draw(values)
        except (KeyError, IndexError, TypeError):
            continue  # an earlier mutation removed or replaced this path
    return doc


@FUZZ
@given(mutated())
def test_a_mutated_scene_parses_or_raises_scene_error(tmp_path_factory, doc):
    folder = tmp_path_factory.getbasetemp()
    try:
        parse_scene(doc, "fuzz.toml", folder)
    except SceneError as exc:
        assert exc.problems and all(p.startswith("fuzz.toml: ") for p in exc.problems)


@FUZZ
@given(st.one_of(st.binary(max_size=400), st.text(max_size=400)))
def test_random_bytes_and_text_give_scene_error(tmp_path_factory, content):
    path = tmp_path_factory.getbasetemp() / "random.toml"
    if isinstance(content, str):
        path.write_text(content, encoding="utf-8", errors="surrogatepass")
    else:
        path.write_bytes(content)
    with pytest.raises(SceneError):
        load_scene(path)


@pytest.mark.parametrize("text, words", [
    ("a = " + "[" * 600 + "]" * 600, "nested too deeply"),
    ("format = 1\nname = 'x'\n[target]\nshape = 'sphere'\nradius = " + "9" * 400
     + "\nposition = [0, 0]\n", "target.radius: expected a finite number"),
    ("format = 1\nname = 'x'\n[target]\nshape = 'sphere'\nradius = 0.04\nposition = [0, 0]\n"
     "[[objects]]\nmesh = 'ycb:" + "a" * 300 + "'\nposition = [0.1, 0.1]\n",
     "objects[0].mesh: expected a mesh name"),
    ("format = 1\nname = 'x'\n[target]\nshape = 'sphere'\nradius = 0.04\nposition = [0, 0]\n"
     "[[objects]]\nmesh = 'ycb:../../../etc/passwd'\nposition = [0.1, 0.1]\n",
     "expected a YCB catalogue name"),
    ("format = 1\nname = 'x'\n[target]\nshape = 'sphere'\nradius = 0.04\nposition = [0, 0]\n"
     "[[objects]]\nmesh = '/dev/zero'\nposition = [0.1, 0.1]\n", "expected a regular mesh"),
    ("format = 1\nname = 'x'\n[target]\nmesh = 'ycb:054_softball'\nscale = nan\n"
     "position = [0, 0]\n", "target.scale: expected a finite number"),
    ("format = 1\nname = 'x'\n[target]\nshape = 'box'\nsize = [1e300, 0.1, 0.1]\n"
     "position = [0, 0]\n", "target.size: expected numbers of magnitude at most 1"),
    ("format = 1\nname = 'x'\n[target]\nshape = 'sphere'\nradius = 0.04\nyaw = 1e308\n"
     "position = [0, 0]\n", "target.yaw"),
    ("format = 1\nname = 'x'\n[workspace]\nx = [-3000, 3000]\n[target]\nshape = 'sphere'\n"
     "radius = 0.04\nposition = [0, 0]\n", "workspace.x"),
    ("format = 1\nname = 'x'\n[workspace]\nz = [-0.5, -0.1]\n[target]\nshape = 'sphere'\n"
     "radius = 0.04\nposition = [0, 0]\n", "workspace.z"),
    ("format = 1\nname = 'x'\n[camera]\nposition = [0.8, 0, -0.3]\n[target]\nshape = 'sphere'"
     "\nradius = 0.04\nposition = [0, 0]\n", "the camera must be above the table"),
])
def test_each_crash_and_absurd_value_found_by_fuzzing_is_a_scene_error(tmp_path, text, words):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(SceneError) as exc:
        load_scene(path)
    assert any(words in p for p in exc.value.problems), exc.value.problems
