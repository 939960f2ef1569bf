"""The compiled chain kinematics and IK against MuJoCo's (the reference)."""

from __future__ import annotations

import numpy as np
import pytest

from cluttersearch.robot.chain import chain_fk, rotation_error
from cluttersearch.robot.kinematics import RobotKinematics, _rotation_error
from cluttersearch.robot.model import dual_iiwa7, single_iiwa7
from cluttersearch.robot.poses import tool_pose_down


@pytest.fixture(scope="module", params=["left", "right", "single"])
def kin(request):
    arm = (single_iiwa7((0.6, 0.0, 0.7)).arms[0] if request.param == "single"
           else dual_iiwa7().arm(request.param))
    return RobotKinematics(arm)


def test_forward_kinematics_matches_mujoco(kin):
    rng = np.random.default_rng(0)
    c = kin.chain
    for _ in range(50):
        q = rng.uniform(kin.lower, kin.upper)
        pos, rot, _, _ = chain_fk(q, c.base_pos, c.base_rot, c.link_pos, c.link_rot, c.axis,
                                  c.anchor, c.tip_pos, c.tip_rot)
        ref = kin.tool_pose(q)
        assert np.allclose(pos, ref[:3, 3], atol=1e-12)
        assert np.allclose(rot, ref[:3, :3], atol=1e-12)


def test_rotation_error_matches_the_reference():
    rng = np.random.default_rng(1)
    for _ in range(200):
        a, b = (np.linalg.qr(rng.normal(size=(3, 3)))[0] for _ in range(2))
        a *= np.sign(np.linalg.det(a))
        b *= np.sign(np.linalg.det(b))
        assert np.allclose(rotation_error(a, b), _rotation_error(a, b), atol=1e-9)
    assert np.allclose(rotation_error(np.eye(3), np.eye(3)), 0.0)


@pytest.mark.parametrize("side", ["left", "right"])
def test_ik_matches_the_mujoco_reference(side):
    kin = RobotKinematics(dual_iiwa7().arm(side))
    rng = np.random.default_rng(2)
    seed = kin.arm.parked_q
    agree = 0
    for _ in range(40):
        target = tool_pose_down((rng.uniform(-0.3, 0.3), rng.uniform(-0.35, 0.35),
                                 rng.uniform(0.03, 0.3)), rng.uniform(-np.pi, np.pi))
        fast, ref = kin.solve(target, seed), kin.solve_reference(target, seed)
        assert fast.ok == ref.ok
        if fast.ok:
            assert np.allclose(fast.q, ref.q, atol=1e-8)
            agree += 1
        else:  # both fail; 120 iterations apart from rounding, the final errors may differ
            assert fast.position_error > 0.003 or fast.rotation_error > 0.03
    assert agree >= 10  # most of the table is reachable


def test_the_collision_spheres_match_mujocos_kinematics(kin):
    """RobotSpheres.at (the compiled body tree, chain.tree_spheres) against at_reference
    (MuJoCo's mj_kinematics), fingers open and closed."""
    from cluttersearch.robot.collision import RobotSpheres

    spheres = RobotSpheres(kin)
    rng = np.random.default_rng(1)
    for _ in range(50):
        q = rng.uniform(kin.lower, kin.upper)
        opening = float(rng.uniform(0.0, kin.arm.max_opening))
        assert np.allclose(spheres.at(q, opening), spheres.at_reference(q, opening),
                           atol=1e-12, rtol=0)
    assert spheres.at(q).shape == (len(spheres.is_hand), 4)


def test_a_body_tree_refuses_joints_it_was_not_given(kin):
    from cluttersearch.robot.chain import BodyTree

    model = kin.model
    hand = model.body(f"{kin.arm.prefix}finger_left").id
    with pytest.raises(ValueError, match="not a listed hinge or slide"):
        BodyTree.from_model(model, [hand], [model.joint(n).id for n in kin.arm.joint_names])


@pytest.mark.parametrize("robot", ["dual", "single"])
def test_the_chain_from_the_arms_data_equals_the_compiled_models(robot):
    """Chain.from_arm (no MuJoCo) against Chain.from_model on the arm's compiled MJCF: every
    field bit for bit, for the turned mounts of the two-arm robot and the upright one-arm."""
    from dataclasses import fields

    from cluttersearch.robot.chain import Chain
    from cluttersearch.robot.kinematics import RobotKinematics
    from cluttersearch.robot.model import dual_iiwa7, single_iiwa7

    model = dual_iiwa7() if robot == "dual" else single_iiwa7((0.0, -0.6, 0.0))
    for arm in model.arms:
        kin = RobotKinematics(arm)
        compiled = Chain.from_model(kin.model, kin.model.site(f"{arm.prefix}tcp").id,
                                    [kin.model.joint(n).id for n in arm.joint_names])
        built = Chain.from_arm(arm)
        for f in fields(Chain):
            assert np.array_equal(getattr(built, f.name), getattr(compiled, f.name)), f.name


def test_the_tool_pose_matches_mujocos(kin):
    """RobotKinematics.tool_pose (the compiled chain) against tool_pose_reference (MuJoCo)."""
    rng = np.random.default_rng(2)
    for _ in range(50):
        q = rng.uniform(kin.lower, kin.upper)
        assert np.allclose(kin.tool_pose(q), kin.tool_pose_reference(q), atol=1e-12, rtol=0)


def test_the_arms_geoms_from_its_data_equal_the_compiled_models():
    """iiwa7.body_data's geoms (kind, size, pos, rot) and bodies against the compiled MJCF,
    bit for bit: the spheres built from the data are MuJoCo's geoms'."""
    import mujoco

    from cluttersearch.robot import iiwa7
    from cluttersearch.robot.chain import _quat_to_mat
    from cluttersearch.robot.kinematics import RobotKinematics
    from cluttersearch.robot.model import dual_iiwa7

    kinds = {"capsule": mujoco.mjtGeom.mjGEOM_CAPSULE, "box": mujoco.mjtGeom.mjGEOM_BOX,
             "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER}
    arm = dual_iiwa7().arms[0]
    model = RobotKinematics(arm).model
    for body in iiwa7.body_data(arm.mount_position, arm.mount_quaternion):
        b = model.body(arm.prefix + body["name"])
        assert np.array_equal(model.body_pos[b.id], body["pos"]), body["name"]
        assert np.array_equal(_quat_to_mat(model.body_quat[b.id]), body["rot"]), body["name"]
        assert int(model.body_geomnum[b.id]) == len(body["geoms"]), body["name"]
        for k, (kind, size, pos, rot) in enumerate(body["geoms"]):
            g = int(model.body_geomadr[b.id]) + k
            assert model.geom_type[g] == kinds[kind]
            assert np.array_equal(model.geom_size[g], size)
            assert np.array_equal(model.geom_pos[g], pos)
            assert np.array_equal(_quat_to_mat(model.geom_quat[g]), rot)
