"""The KUKA LBR iiwa 7 R800 and a parallel-jaw gripper, written as this project's own MJCF.

Kinematics from KUKA's published data (DH: d1 = 0.340, d3 = 0.400, d5 = 0.400, d7 = 0.126 m;
joint axes z, y, z, -y, z, y, z with all joints at zero pointing straight up); joint limits
+-170, +-120, +-170, +-120, +-170, +-120, +-175 degrees; maximum joint speeds 98, 98, 100, 130,
140, 180, 180 degrees/s. Collision shapes are capsules around each link. Links carry gravity
compensation, so joint position servos hold the arm like KUKA's own controller does.

The gripper: a palm and two fingers on slide joints, opening 0 to MAX_OPENING metres. The tool
centre point (site "tcp") lies between the fingers, TCP_OFFSET beyond the flange along the
flange z axis; with the hand pointing down the fingers close along the tool y axis.
"""

from __future__ import annotations

import numpy as np

JOINT_NAMES: tuple[str, ...] = tuple(f"iiwa_joint_{i}" for i in range(1, 8))
JOINT_LIMITS = np.deg2rad(np.array([170, 120, 170, 120, 170, 120, 175], dtype=np.float64))
JOINT_SPEED_LIMITS = np.deg2rad(np.array([98, 98, 100, 130, 140, 180, 180], dtype=np.float64))
FLANGE_OFFSET = 0.045  # metres, joint 7 to flange
TCP_OFFSET = 0.095  # metres, flange to tool centre point
FINGER_LENGTH = 0.06
FINGER_TIP = 0.11  # metres, flange to finger tips
MAX_OPENING = 0.14  # metres between the finger pads
BASE_CYLINDER = (0.07, 0.075)  # metres: the base's collision cylinder, radius and half height
HAND_BOX = (0.03, 0.08, 0.022)  # metres: the palm's half sizes
FINGER_HALF = (0.012, 0.006)  # metres: a finger box's half sizes across (x, closing y)
HOME_CONFIGURATION = np.array([0.0, 1.0, 0.0, 0.5, 0.0, 0.5, 0.0])
"""Joint angles (radians) that fold an upright arm up behind its base, out of the camera's
view (the parked pose of the one-arm model)."""

READY_CONFIGURATION = np.array([0.0, -0.4, 0.0, 1.6, 0.0, -1.1, 0.0])
"""An upright arm's configuration with the hand above the table pointing down (an IK seed)."""

# (joint offset along parent z, axis, capsule radius, link length to the next joint, mass kg)
_LINKS = [
    (0.150, "0 0 1", 0.065, 0.190, 3.4),
    (0.190, "0 1 0", 0.065, 0.210, 3.4),
    (0.210, "0 0 1", 0.060, 0.190, 3.2),
    (0.190, "0 -1 0", 0.060, 0.210, 2.7),
    (0.210, "0 0 1", 0.055, 0.190, 1.7),
    (0.190, "0 1 0", 0.050, 0.081, 1.8),
    (0.081, "0 0 1", 0.040, FLANGE_OFFSET, 0.3),
]
_KP = (2500, 2500, 1500, 1500, 600, 400, 200)


def arm_bodies_xml(prefix: str, base: tuple[float, float, float],
                   quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0),
                   rgba: str = "0.9 0.45 0.1 1") -> str:
    """The arm and gripper as a <body> tree (MJCF fragment): its base at `base` (metres, world)
    turned by `quat` (w, x, y, z); every name starts with `prefix` (one per arm)."""
    q = " ".join(f"{v:.8f}" for v in quat)
    lines = [f'<body name="{prefix}iiwa_base" pos="{base[0]} {base[1]} {base[2]}" quat="{q}">',
             '  <inertial pos="0 0 0.07" mass="5" diaginertia="0.05 0.05 0.05"/>',
             f'  <geom class="robot" type="cylinder" size="{BASE_CYLINDER[0]} {BASE_CYLINDER[1]}" '
             f'pos="0 0 {BASE_CYLINDER[1]}" rgba="{rgba}"/>']
    indent = "  "
    for i, (offset, axis, radius, length, mass) in enumerate(_LINKS, start=1):
        limit = np.rad2deg(JOINT_LIMITS[i - 1])
        lines.append(f'{indent}<body name="{prefix}iiwa_link_{i}" pos="0 0 {offset}" '
                     'gravcomp="1">')
        lines.append(f'{indent}  <inertial pos="0 0 {length / 2}" mass="{mass}" '
                     f'diaginertia="0.02 0.02 0.01"/>')
        lines.append(f'{indent}  <joint name="{prefix}iiwa_joint_{i}" axis="{axis}" '
                     f'range="{-limit:.3f} {limit:.3f}" damping="8" armature="0.2"/>')
        lines.append(f'{indent}  <geom class="robot" type="capsule" size="{radius}" '
                     f'fromto="0 0 {0.02 if i > 1 else 0.0} 0 0 {length}" rgba="{rgba}"/>')
        indent += "  "
    hand = [
        f'<body name="{prefix}hand" pos="0 0 {FLANGE_OFFSET}" gravcomp="1">',
        '  <inertial pos="0 0 0.03" mass="0.6" diaginertia="0.002 0.002 0.002"/>',
        f'  <geom class="robot" type="box" size="{HAND_BOX[0]} {HAND_BOX[1]} {HAND_BOX[2]}" '
        f'pos="0 0 {HAND_BOX[2]}" '
        'rgba="0.2 0.2 0.2 1"/>',
        f'  <site name="{prefix}tcp" pos="0 0 {TCP_OFFSET}" size="0.005" rgba="1 0 0 1"/>',
        f'  <body name="{prefix}finger_left" pos="0 0 {FINGER_TIP - FINGER_LENGTH / 2}" '
        'gravcomp="1">',
        '    <inertial pos="0 0 0" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>',
        f'    <joint name="{prefix}finger_left" type="slide" axis="0 1 0" '
        f'range="0 {MAX_OPENING / 2}" damping="5" armature="0.01"/>',
        f'    <geom class="finger" type="box" size="{FINGER_HALF[0]} {FINGER_HALF[1]} '
        f'{FINGER_LENGTH / 2}" '
        'pos="0 0.006 0"/>',
        '  </body>',
        f'  <body name="{prefix}finger_right" pos="0 0 {FINGER_TIP - FINGER_LENGTH / 2}" '
        'gravcomp="1">',
        '    <inertial pos="0 0 0" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>',
        f'    <joint name="{prefix}finger_right" type="slide" axis="0 -1 0" '
        f'range="0 {MAX_OPENING / 2}" damping="5" armature="0.01"/>',
        f'    <geom class="finger" type="box" size="{FINGER_HALF[0]} {FINGER_HALF[1]} '
        f'{FINGER_LENGTH / 2}" '
        'pos="0 -0.006 0"/>',
        '  </body>',
        '</body>',
    ]
    lines += [indent + h for h in hand]
    for _ in _LINKS:
        indent = indent[:-2]
        lines.append(f"{indent}</body>")
    lines.append("</body>")
    return "\n".join(lines)


def quat_matrix(quat: np.ndarray) -> np.ndarray:
    """(3, 3) float64 rotation of a unit (w, x, y, z) quaternion by MuJoCo's formula
    (mju_quat2Mat, to the bit), so that data built here equal the compiled model's."""
    w, x, y, z = (float(v) for v in quat)
    if w == 1.0 and x == y == z == 0.0:
        return np.eye(3)
    return np.array([[w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z]])


def mount_rotation(quat: tuple[float, float, float, float]) -> np.ndarray:
    """(3, 3) float64 rotation of the arm's base as its MJCF states it: the (w, x, y, z)
    quaternion written to 8 decimals, normalised, as MuJoCo turns it into a matrix."""
    q = np.array([float(f"{v:.8f}") for v in quat])
    return quat_matrix(q / np.sqrt(q @ q))


CAPSULE_QUAT = np.array([np.cos(np.pi / 2), np.sin(np.pi / 2), 0.0, 0.0])
"""The orientation MuJoCo gives a capsule written `fromto` upward along its body's z axis
(half a turn about x: the geom's z runs from `to` down to `from`)."""


def chain_data(base: tuple[float, float, float],
               quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
               ) -> dict[str, np.ndarray]:
    """The arm's kinematic chain from its base (metres, table frame) to the tool centre
    point, from this module's link table, as robot.chain.Chain's fields: what
    `arm_bodies_xml` compiles to, without MuJoCo."""
    rot = mount_rotation(quat)
    n = len(_LINKS)
    link_pos = np.zeros((n, 3))
    link_pos[1:, 2] = [offset for offset, *_ in _LINKS[1:]]
    axes = np.array([[float(v) for v in axis.split()] for _, axis, *_ in _LINKS])
    return {"base_pos": np.asarray(base, np.float64) + rot @ np.array([0.0, 0.0, _LINKS[0][0]]),
            "base_rot": rot, "link_pos": link_pos,
            "link_rot": np.repeat(np.eye(3)[None], n, axis=0), "axis": axes,
            "anchor": np.zeros((n, 3)),
            "tip_pos": np.array([0.0, 0.0, FLANGE_OFFSET + TCP_OFFSET]),
            "tip_rot": np.eye(3)}


def body_data(base: tuple[float, float, float],
              quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)) -> list[dict]:
    """The arm's bodies as `arm_bodies_xml` writes them, parents first, without MuJoCo: each
    a dict of name (without the prefix), parent (index in this list, -1: the table frame),
    pos (3,) and rot (3, 3) from the parent, joint ("fixed", "hinge", "slide"), joint name,
    axis (3,), and geoms: (kind "capsule" | "cylinder" | "box", size (3,) MuJoCo's half
    sizes, pos (3,) and rot (3, 3) in the body). Metres."""
    z = np.zeros(3)
    out = [{"name": "iiwa_base", "parent": -1, "pos": np.asarray(base, np.float64),
            "rot": mount_rotation(quat), "joint": "fixed", "joint_name": None, "axis": z,
            "geoms": [("cylinder", np.array([*BASE_CYLINDER, 0.0]),
                       np.array([0.0, 0.0, BASE_CYLINDER[1]]), np.eye(3))]}]
    for i, (offset, axis, radius, length, _) in enumerate(_LINKS, start=1):
        start = 0.02 if i > 1 else 0.0
        out.append({"name": f"iiwa_link_{i}", "parent": i - 1,
                    "pos": np.array([0.0, 0.0, offset]), "rot": np.eye(3), "joint": "hinge",
                    "joint_name": f"iiwa_joint_{i}",
                    "axis": np.array([float(v) for v in axis.split()]),
                    "geoms": [("capsule", np.array([radius, 0.5 * (length - start), 0.0]),
                               np.array([0.0, 0.0, 0.5 * (start + length)]),
                               quat_matrix(CAPSULE_QUAT))]})
    hand = len(out)
    out.append({"name": "hand", "parent": hand - 1, "pos": np.array([0.0, 0.0, FLANGE_OFFSET]),
                "rot": np.eye(3), "joint": "fixed", "joint_name": None, "axis": z,
                "geoms": [("box", np.array(HAND_BOX), np.array([0.0, 0.0, HAND_BOX[2]]),
                           np.eye(3))]})
    for side, sign in (("left", 1.0), ("right", -1.0)):
        out.append({"name": f"finger_{side}", "parent": hand,
                    "pos": np.array([0.0, 0.0, FINGER_TIP - FINGER_LENGTH / 2]),
                    "rot": np.eye(3), "joint": "slide", "joint_name": f"finger_{side}",
                    "axis": np.array([0.0, sign, 0.0]),
                    "geoms": [("box", np.array([*FINGER_HALF, FINGER_LENGTH / 2]),
                               np.array([0.0, sign * FINGER_HALF[1], 0.0]), np.eye(3))]})
    return out


def robot_defaults_xml() -> str:
    """<default> classes used by the arm fragment (collision bits: robot = 2)."""
    return """
    <default class="robot">
      <geom contype="2" conaffinity="0" group="2" friction="0.8 0.02 0.001"/>
    </default>
    <default class="finger">
      <geom contype="2" conaffinity="0" group="2" friction="1.5 0.05 0.001" condim="4"
            rgba="0.15 0.15 0.15 1" solref="0.005 1"/>
    </default>"""


def joint_names(prefix: str) -> tuple[str, ...]:
    """The arm's seven joint names in the MJCF built with `prefix`."""
    return tuple(f"{prefix}{name}" for name in JOINT_NAMES)


def actuators_xml(prefix: str) -> str:
    """Joint position servos for the arm and the two fingers (names start with `prefix`)."""
    lines = []
    for i, kp in enumerate(_KP, start=1):
        limit = np.rad2deg(JOINT_LIMITS[i - 1])
        lines.append(f'<position name="{prefix}act_{i}" joint="{prefix}iiwa_joint_{i}" '
                     f'kp="{kp}" ctrlrange="{-limit:.3f} {limit:.3f}" forcerange="-300 300"/>')
    for side in ("left", "right"):
        lines.append(f'<position name="{prefix}act_finger_{side}" joint="{prefix}finger_{side}" '
                     f'kp="400" ctrlrange="0 {MAX_OPENING / 2}" forcerange="-25 25"/>')
    return "\n".join(lines)
