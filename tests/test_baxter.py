"""Baxter MJCF against the public URDF (hpp-baxter), and its physics."""

import collections
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from doffsim import contacts
from doffsim.errors import UnknownNameError
from doffsim.paths import baxter_mjcf_dir
from doffsim.robot import names
from doffsim.robot.baxter import check_tools, home_configuration, load_baxter_spec
from doffsim.robot.reference import baxter_urdf_path, load_reference_baxter
from doffsim.scene.simulate import step_checked

POS_TOL = 1e-3  # [m], the bound
ANG_TOL = 0.01  # [rad]


@pytest.fixture(scope="module")
def reference():
    return load_reference_baxter()


@pytest.fixture(scope="module")
def baxter():
    return mujoco.MjModel.from_xml_path(str(baxter_mjcf_dir() / "scene.xml"))


@pytest.fixture(scope="module")
def urdf():
    return ET.parse(baxter_urdf_path()).getroot()


def _pose(xpos, xmat):
    T = np.eye(4)
    T[:3, :3] = np.asarray(xmat).reshape(3, 3)
    T[:3, 3] = xpos
    return T


def _angle(R):
    return float(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)))


def test_tool_sites_match_urdf_forward_kinematics(baxter, reference):
    """Both tool sites match the URDF's left/right_gripper frames at 200 random configurations."""
    rng = np.random.default_rng(0)
    data, ref_data = mujoco.MjData(baxter), mujoco.MjData(reference)
    worst_pos = worst_ang = 0.0
    joints = [j for arm in names.ARMS for j in names.arm_joints(arm)]
    for _ in range(200):
        for joint in joints:
            lo, hi = baxter.joint(joint).range
            q = rng.uniform(lo, hi)
            data.qpos[baxter.joint(joint).qposadr[0]] = q
            ref_data.qpos[reference.joint(joint).qposadr[0]] = q
        mujoco.mj_kinematics(baxter, data)
        mujoco.mj_kinematics(reference, ref_data)
        base = data.site(names.BASE_SITE)
        T_world_base = _pose(base.xpos, base.xmat)
        for arm in names.ARMS:
            site = data.site(names.tool_site(arm))
            T_base_site = np.linalg.inv(T_world_base) @ _pose(site.xpos, site.xmat)
            frame = ref_data.body(f"{arm}_gripper")  # the URDF's endpoint link
            T_ref = _pose(frame.xpos, frame.xmat)
            worst_pos = max(worst_pos, np.linalg.norm(T_base_site[:3, 3] - T_ref[:3, 3]))
            worst_ang = max(worst_ang, _angle(T_base_site[:3, :3].T @ T_ref[:3, :3]))
    assert worst_pos < POS_TOL
    assert worst_ang < ANG_TOL


def test_q_zero_matches_published_endpoint(baxter):
    """At q = 0 the left gripper sits at (0.908972, 1.103976, 0.320976) in the base frame."""
    data = mujoco.MjData(baxter)
    mujoco.mj_kinematics(baxter, data)
    offset = data.site(names.tool_site("left")).xpos - data.site(names.BASE_SITE).xpos
    np.testing.assert_allclose(offset, [0.908972, 1.103976, 0.320976], atol=1e-5)
    # The base frame is 0.9242 m above the floor (world z = 0).
    assert data.site(names.BASE_SITE).xpos[2] == pytest.approx(0.9242)


def _urdf_joint(urdf, name):
    return next(j for j in urdf.findall("joint") if j.get("name") == name)


@pytest.mark.parametrize("arm", names.ARMS)
def test_joint_names_limits_and_damping_are_the_urdfs(baxter, urdf, arm):
    for joint in names.arm_joints(arm):
        element = _urdf_joint(urdf, joint)
        limit = element.find("limit")
        np.testing.assert_allclose(
            baxter.joint(joint).range,
            [float(limit.get("lower")), float(limit.get("upper"))],
            atol=1e-9,
        )
        assert baxter.dof_damping[baxter.joint(joint).dofadr[0]] == pytest.approx(
            float(element.find("dynamics").get("damping"))
        )
        # Servo torque limits are the URDF effort limits.
        actuator = baxter.actuator(joint)
        assert actuator.forcerange[1] == pytest.approx(float(limit.get("effort")))
    urdf_arm = "l" if arm == "left" else "r"
    for ours, theirs in zip(
        names.finger_joints(arm),
        (f"{urdf_arm}_gripper_l_finger_joint", f"{urdf_arm}_gripper_r_finger_joint"),
        strict=True,
    ):
        limit = _urdf_joint(urdf, theirs).find("limit")
        np.testing.assert_allclose(
            baxter.joint(ours).range, [float(limit.get("lower")), float(limit.get("upper"))]
        )
        assert baxter.joint(ours).type == mujoco.mjtJoint.mjJNT_SLIDE


@pytest.mark.parametrize(
    "link",
    [
        "upper_shoulder",
        "lower_shoulder",
        "upper_elbow",
        "lower_elbow",
        "upper_forearm",
        "lower_forearm",
        "wrist",
    ],
)
def test_link_inertials_are_the_urdfs(baxter, urdf, link):
    element = next(e for e in urdf.findall("link") if e.get("name") == f"left_{link}")
    inertial = element.find("inertial")
    for arm in names.ARMS:
        body = baxter.body(f"{arm}_{link}")
        assert body.mass[0] == pytest.approx(float(inertial.find("mass").get("value")))
        com = [float(v) for v in inertial.find("origin").get("xyz").split()]
        np.testing.assert_allclose(body.ipos, com, atol=1e-9)
        i = inertial.find("inertia").attrib
        full = np.array(
            [
                [float(i["ixx"]), float(i["ixy"]), float(i["ixz"])],
                [float(i["ixy"]), float(i["iyy"]), float(i["iyz"])],
                [float(i["ixz"]), float(i["iyz"]), float(i["izz"])],
            ]
        )
        # MuJoCo diagonalises: compare eigenvalues (principal moments).
        np.testing.assert_allclose(
            np.sort(body.inertia), np.sort(np.linalg.eigvalsh(full)), rtol=1e-6
        )


def test_home_keyframe_is_bent_and_well_conditioned(baxter):
    """q = 0 is a straight, near-singular arm; home is far better conditioned."""
    data = mujoco.MjData(baxter)
    key = baxter.key("home")
    dofs = [baxter.joint(j).dofadr[0] for j in names.arm_joints("left")]
    measure = {}
    for label, q in (("zero", np.zeros(baxter.nq)), ("home", key.qpos)):
        data.qpos[:] = q
        mujoco.mj_forward(baxter, data)
        jacp, jacr = np.zeros((3, baxter.nv)), np.zeros((3, baxter.nv))
        mujoco.mj_jacSite(baxter, data, jacp, jacr, baxter.site("left_gripper").id)
        measure[label] = np.prod(np.linalg.svd(np.vstack([jacp, jacr])[:, dofs], compute_uv=False))
    # Measured: 0.0023 at q = 0, 0.082 at home (6 x 7 Jacobian, Yoshikawa).
    assert measure["home"] > 10 * measure["zero"]
    assert abs(key.qpos[baxter.joint("left_e1").qposadr[0]]) > 0.5


def test_home_holds_still_without_contacts(baxter):
    data = mujoco.MjData(baxter)
    mujoco.mj_resetDataKeyframe(baxter, data, baxter.key("home").id)
    step_checked(baxter, data, 1000)
    assert data.ncon == 0
    np.testing.assert_allclose(data.qpos, baxter.key("home").qpos, atol=1e-4)


def test_no_permanent_self_contact(baxter):
    """No body pair is in contact at almost every configuration (a modelling error
    that would cost physics speed); arms can still touch the torso and each other."""
    rng = np.random.default_rng(1)
    data = mujoco.MjData(baxter)
    counts = collections.Counter()
    samples = 1500
    for _ in range(samples):
        for j in range(baxter.njnt):
            lo, hi = baxter.jnt_range[j]
            data.qpos[baxter.jnt_qposadr[j]] = rng.uniform(lo, hi)
        mujoco.mj_forward(baxter, data)
        counts.update(
            {
                tuple(sorted((baxter.geom_bodyid[c.geom1], baxter.geom_bodyid[c.geom2])))
                for c in data.contact[: data.ncon]
            }
        )
    frequent = {
        tuple(baxter.body(b).name for b in pair): n / samples
        for pair, n in counts.items()
        if n / samples > 0.5
    }
    assert not frequent
    # Self-collision is on: the elbows do meet the torso in some configurations.
    upper_elbow_torso = (baxter.body("torso").id, baxter.body("left_upper_elbow").id)
    assert counts[tuple(sorted(upper_elbow_torso))] > 0


def test_gripper_fingers_mimic_and_open(baxter):
    data = mujoco.MjData(baxter)
    mujoco.mj_resetDataKeyframe(baxter, data, baxter.key("home").id)
    actuator = baxter.actuator(names.gripper_actuator("left")).id
    l_adr, r_adr = (baxter.joint(j).qposadr[0] for j in names.finger_joints("left"))
    for target in (0.0, 0.015):
        data.ctrl[actuator] = target
        step_checked(baxter, data, 500)
        assert data.qpos[l_adr] == pytest.approx(target, abs=1e-3)
        assert data.qpos[r_adr] == pytest.approx(-data.qpos[l_adr], abs=1e-3)


@pytest.mark.parametrize("arm", names.ARMS)
def test_suction_mounts_on_either_arm(arm):
    spec = load_baxter_spec({arm: "suction"}, scene=True)
    model = spec.compile()
    other = "right" if arm == "left" else "left"
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, names.gripper_body(arm)) == -1
    assert model.actuator(names.suction_actuator(arm)).trntype == mujoco.mjtTrn.mjTRN_BODY
    assert model.body(names.gripper_body(other)).id > 0
    assert model.opt.noslip_iterations >= 10
    # The suction tool is shorter than the gripper: its TCP is nearer the hand.
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    hand = data.body(names.hand_body(arm)).xpos
    reach = np.linalg.norm(data.site(names.tool_site(arm)).xpos - hand)
    assert 0.08 < reach < 0.1327 + 0.025
    step_checked(model, data, 200)


def test_bad_tool_names():
    with pytest.raises(UnknownNameError, match="gripper, suction"):
        check_tools({"left": "magnet"})
    with pytest.raises(UnknownNameError, match="left, right"):
        check_tools({"middle": "gripper"})


def test_geom_classes_and_collision_bits(baxter):
    """Visual geoms (group 2) never collide; collision geoms (group 3) use the robot bit."""
    robot_bodies = {baxter.body(n).id for n in names.STATIC_BODIES}
    for g in range(baxter.ngeom):
        body = baxter.geom_bodyid[g]
        if body == 0:  # the floor
            assert baxter.geom_contype[g] == contacts.WORLD
            assert baxter.geom_conaffinity[g] == contacts.affinity(contacts.WORLD)
            continue
        robot_bodies.add(body)
        if baxter.geom_group[g] == 2:
            assert baxter.geom_contype[g] == 0 and baxter.geom_conaffinity[g] == 0
        else:
            assert baxter.geom_group[g] == 3
            assert baxter.geom_contype[g] == contacts.ROBOT
            assert baxter.geom_conaffinity[g] == contacts.affinity(contacts.ROBOT)
            assert baxter.geom_type[g] != mujoco.mjtGeom.mjGEOM_MESH
    # Every moving body has a real mass.
    for b in range(1, baxter.nbody):
        if baxter.body_jntnum[b] > 0:
            assert baxter.body_mass[b] > 0.01 and (baxter.body_inertia[b] > 0).all()


def test_home_configuration_lists_every_joint(baxter):
    home = home_configuration()
    assert set(home) == {baxter.joint(j).name for j in range(baxter.njnt)}
    assert home["left_s1"] == pytest.approx(-0.55)


def test_the_joint_range_table_is_the_urdfs(urdf):
    # names.JOINT_RANGES (what plan files are checked against) against the public URDF.
    for arm in names.ARMS:
        for kind, (lower, upper) in names.JOINT_RANGES.items():
            joint = urdf.find(f"joint[@name='{arm}_{kind}']")
            limit = joint.find("limit")
            assert float(limit.get("lower")) == pytest.approx(lower, abs=1e-9)
            assert float(limit.get("upper")) == pytest.approx(upper, abs=1e-9)
