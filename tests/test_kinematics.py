"""Rig kinematics (motionpath.kinematics): forward kinematics against independent references
built with scipy.spatial.transform.Rotation, round trips FK(IK(pose)) to 0.01 mm and 0.001 deg
and IK(FK(joints)) on the chosen branch, branch continuity along paths, and every error."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from motionpath.errors import InputError
from motionpath.kinematics import (
    Frame,
    Jib,
    PanTiltHead,
    Pose,
    SerialChain,
    SingularPoseError,
    SliderHead,
    TargetAtCameraError,
    UnreachablePoseError,
    pose_error,
    pose_looking_at,
    solve_path,
)

MM, DEG = 0.01, 0.001
RNG = np.random.default_rng(19)


def scipy_pose(position, rotation: Rotation) -> Pose:
    return Pose(position, rotation.as_quat())


def assert_same_pose(a: Pose, b: Pose, mm: float = 1e-9, deg: float = 1e-9) -> None:
    dist, ang = pose_error(a, b)
    assert dist.max() < mm and ang.max() < deg, (dist.max(), ang.max())


def random_frame(rng, scale=500.0) -> Frame:
    return Frame(tuple(rng.uniform(-scale, scale, 3)), tuple(Rotation.random(rng=rng).as_quat()))


def head_joints(rng, n, roll=True, tilt=80.0):
    cols = [rng.uniform(-180, 180, n), rng.uniform(-tilt, tilt, n)]
    if roll:
        cols.append(rng.uniform(-180, 180, n))
    return np.column_stack(cols)


# --- pan/tilt head --------------------------------------------------------------------------


def head_reference(head: PanTiltHead, q: np.ndarray) -> Pose:
    """The head's FK composed by scipy: mount * Rz(pan) Rx(tilt) Ry(roll)."""
    angles = q if head.roll else np.column_stack([q, np.zeros(len(q))])
    rel = Rotation.from_euler("ZXY", angles, degrees=True)
    mount = Rotation.from_quat(head.mount.quat)
    offset = np.array([0.0, 0.0, head.tilt_height]) + rel.apply(head.nodal_offset)
    return scipy_pose(head.mount.p + mount.apply(offset), mount * rel)


@pytest.mark.parametrize("roll", [True, False])
def test_head_fk_matches_scipy_and_the_camera_convention(roll):
    head = PanTiltHead(
        mount=random_frame(RNG), tilt_height=120.0, nodal_offset=(8, 95, 40), roll=roll
    )
    q = head_joints(RNG, 50, roll)
    assert_same_pose(head.fk(q), head_reference(head, q))
    # at zero, an unmounted head without offsets looks along +Y; +pan turns the view left
    plain = PanTiltHead()
    view = plain.fk([[90.0, 0.0], [0.0, 30.0]]).view_axis
    np.testing.assert_allclose(view[0], [-1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(
        view[1], [0, np.cos(np.radians(30)), np.sin(np.radians(30))], atol=1e-12
    )


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    height=st.floats(-300, 300),
    nodal=st.tuples(*[st.floats(-200, 200)] * 3),
    roll=st.booleans(),
)
def test_head_round_trips(seed, height, nodal, roll):
    rng = np.random.default_rng(seed)
    head = PanTiltHead(mount=random_frame(rng), tilt_height=height, nodal_offset=nodal, roll=roll)
    q = head_joints(rng, 20, roll, tilt=88.0)
    pose = head.fk(q)
    res = head.ik(pose, reference=q)
    np.testing.assert_allclose(res.joints, q, atol=1e-8)  # IK(FK(q)) = q on q's branch
    assert res.miss.max() < MM and res.miss_deg.max() < DEG
    assert_same_pose(head.fk(res.joints), pose, MM, DEG)
    principal = head.ik(pose)  # without a reference: pan, roll in [-180, 180], |tilt| <= 90
    assert np.all(np.abs(principal.joints[:, 1]) <= 90.0 + 1e-9)
    assert np.all(np.abs(principal.joints) <= 180.0 + 1e-9)
    assert_same_pose(head.fk(principal.joints), pose, MM, DEG)


def test_head_over_the_top_branch_and_turns_are_kept_by_the_reference():
    head = PanTiltHead(tilt_height=50.0, nodal_offset=(0, 80, 30), roll=True)
    q = np.array([[10.0, 120.0, 30.0], [-170.0 + 720.0, 100.0, -150.0 - 360.0]])
    res = head.ik(head.fk(q), reference=q)
    np.testing.assert_allclose(res.joints, q, atol=1e-9)
    flat = head.ik(head.fk(q))  # the principal family: (pan + 180, 180 - tilt, roll + 180)
    np.testing.assert_allclose(flat.joints[0], [-170.0, 60.0, -150.0], atol=1e-9)


def test_two_axis_head_misses_the_roll_it_cannot_make():
    head = PanTiltHead(nodal_offset=(0.0, 0.0, 0.0))
    pose = Pose(
        [[0.0, 0.0, 0.0]], Rotation.from_euler("ZXY", [[30, 10, 5]], degrees=True).as_quat()
    )
    res = head.ik(pose)
    np.testing.assert_allclose(res.joints, [[30.0, 10.0]], atol=1e-9)
    assert res.miss_deg[0] == pytest.approx(5.0, abs=1e-9)
    with pytest.raises(UnreachablePoseError, match=r"at t=2\.0000 s .* misses by 5 deg"):
        solve_path(head, pose, [2.0])


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    nodal=st.tuples(st.floats(-60, 60), st.floats(-100, 150), st.floats(-80, 80)),
    height=st.floats(0, 200),
    roll=st.floats(-90, 90),
)
def test_head_aim_puts_the_target_on_the_offset_view_axis(seed, nodal, height, roll):
    rng = np.random.default_rng(seed)
    head = PanTiltHead(mount=random_frame(rng), tilt_height=height, nodal_offset=nodal, roll=True)
    direction = rng.normal(size=(30, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    target = head.mount.p + direction * rng.uniform(800, 5000, (30, 1))
    res = head.aim(target, roll)
    pose = head.fk(res.joints)
    to = target - pose.position  # independent check: the target is on the view axis, ahead
    cos = np.einsum("ij,ij->i", to, pose.view_axis) / np.linalg.norm(to, axis=1)
    # a target nearer the pan axis than the camera's sideways offset (the nodal offset rolled
    # about the view axis: x cos(roll) + z sin(roll)) cannot be on the view ray: a true miss
    local = (target - head.mount.p) @ Rotation.from_quat(head.mount.quat).as_matrix()
    c, s_ = np.cos(np.radians(roll)), np.sin(np.radians(roll))
    sideways = abs(nodal[0] * c + nodal[2] * s_)
    reachable = np.hypot(local[:, 0], local[:, 1]) > sideways + 1.0
    angle = np.degrees(np.arccos(np.clip(cos, -1, 1)))
    assert angle[reachable].max(initial=0.0) < DEG
    assert res.miss[reachable].max(initial=0.0) < MM
    assert np.all(res.miss[~reachable] > 0)  # told, not hidden
    np.testing.assert_allclose(res.joints[:, 2], roll, atol=1e-12)


def test_aim_refuses_a_target_at_the_nodal_point_and_misses_one_inside_the_offset():
    head = PanTiltHead(tilt_height=100.0, nodal_offset=(50.0, 100.0, 0.0))
    at = head.fk([[0.0, 0.0]]).position
    with pytest.raises(TargetAtCameraError, match="at sample 0 the target is 0 mm"):
        head.aim(at)
    inside = head.aim([[10.0, 0.0, 100.0]])  # 10 mm from the pan axis, offset 50 sideways
    assert inside.miss[0] > 1.0


# --- paths: branch, continuity, singularities -------------------------------------------------


def test_pan_is_continuous_across_180_and_runs_past_360():
    head = PanTiltHead(tilt_height=100.0, nodal_offset=(0, 90, 50))
    t = np.linspace(0.0, 20.0, 4001)
    pan = 150.0 + 36.0 * t  # two full turns and more, crossing +-180 four times
    q = np.column_stack([pan, 20.0 * np.sin(t)])
    sol = solve_path(head, head.fk(q), t, seed=[150.0, 0.0])
    np.testing.assert_allclose(sol.joints, q, atol=1e-8)
    assert np.abs(np.diff(sol.joints[:, 0])).max() < 0.2
    # seeded a turn away, the whole path is a turn away (the seed picks the turn)
    sol2 = solve_path(head, head.fk(q), t, seed=[150.0 - 360.0, 0.0])
    np.testing.assert_allclose(sol2.joints[:, 0], pan - 360.0, atol=1e-8)


def test_a_target_circling_the_camera_twice_gives_720_degrees_of_pan():
    slider = SliderHead(head=PanTiltHead(roll=True))
    t = np.linspace(0, 1, 2001)
    ang = 4 * np.pi * t
    target = np.column_stack([np.cos(ang), np.sin(ang), np.zeros_like(t)]) * 3000.0
    pose = pose_looking_at(np.zeros((t.size, 3)), target, time_s=t)
    sol = solve_path(slider, pose, t)
    assert sol.joints[-1, 1] - sol.joints[0, 1] == pytest.approx(720.0, abs=1e-6)
    assert sol.worst_miss[0] < MM and sol.worst_miss[1] < DEG


def test_over_the_top_keeps_pan_and_carries_tilt_past_90():
    head = PanTiltHead(roll=True, singular_margin_deg=0.0)
    t = np.linspace(0, 2, 401)
    q = np.column_stack([np.full_like(t, 40.0), 45.0 + 90.0 * t, np.zeros_like(t)])
    pose = head.fk(q)
    sol = solve_path(head, pose, t, seed=q[0])
    np.testing.assert_allclose(sol.joints, q, atol=1e-6)
    flat = PanTiltHead(roll=True, over_the_top=False, singular_margin_deg=0.0)
    sol = solve_path(flat, pose, t, seed=q[0])  # the head that cannot: pan swings 180
    assert np.abs(sol.joints[:, 1]).max() <= 90.0 + 1e-9
    assert np.ptp(sol.joints[:, 0]) == pytest.approx(180.0, abs=1e-6)


def test_near_vertical_is_refused_with_the_pan_speed_it_would_demand():
    slider = SliderHead(head=PanTiltHead())
    t = np.linspace(0.0, 4.0, 801)
    # the camera slides under a target 2 m above the rail: the view passes 0.3 deg from vertical
    x = -1000.0 + 500.0 * t
    target = np.array([0.0, 2000.0 * np.tan(np.radians(0.3)), 2000.0])
    pose = pose_looking_at(np.column_stack([x, 0 * t, 0 * t]), target)
    with pytest.raises(SingularPoseError) as err:
        solve_path(slider, pose, t)
    e = err.value
    assert e.time_s == pytest.approx(2.0, abs=0.01)
    assert e.distance_deg == pytest.approx(0.3, abs=0.01)
    assert e.joint == "pan"
    # independent estimate: at closest approach pan turns at v / (horizontal offset) rad/s
    expected = np.degrees(500.0 / (2000.0 * np.tan(np.radians(0.3))))
    assert e.speed == pytest.approx(expected, rel=0.02)
    assert f"pan would turn at {e.speed:.4g} deg/s" in str(e)
    ok = solve_path(slider, pose, t, singular_margin_deg=0.1)  # a margin it stays outside
    assert ok.speeds[:, 1].max() == pytest.approx(expected, rel=0.02)


def test_pose_looking_at_matches_the_direction_and_refuses_a_target_at_the_camera():
    p = RNG.normal(size=(20, 3)) * 1000
    target = RNG.normal(size=(20, 3)) * 1000
    pose = pose_looking_at(p, target, roll_deg=RNG.uniform(-30, 30, 20))
    d = (target - p) / np.linalg.norm(target - p, axis=1, keepdims=True)
    np.testing.assert_allclose(pose.view_axis, d, atol=1e-12)
    target[7] = p[7] + [0.3, 0.0, 0.0]
    with pytest.raises(TargetAtCameraError, match=r"at t=0\.7000 s the target is 0\.3 mm"):
        pose_looking_at(p, target, time_s=np.arange(20) / 10)


# --- slider ---------------------------------------------------------------------------------


def slider_reference(s: SliderHead, q: np.ndarray) -> Pose:
    k = len(s.axis_names)
    head = head_reference(s.head, q[:, k:])
    m = Rotation.from_quat(s.mount.quat)
    carriage = q[:, :k] @ np.asarray(s.axes)
    return scipy_pose(
        s.mount.p + m.apply(carriage + head.position), m * Rotation.from_quat(head.quat)
    )


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), two=st.booleans(), roll=st.booleans())
def test_slider_fk_and_round_trips(seed, two, roll):
    rng = np.random.default_rng(seed)
    axes = (tuple(rng.normal(size=3)),) + ((tuple(rng.normal(size=3)),) if two else ())
    head = PanTiltHead(
        mount=random_frame(rng, 300),
        tilt_height=rng.uniform(0, 200),
        nodal_offset=tuple(rng.uniform(-100, 100, 3)),
        roll=roll,
    )
    try:
        s = SliderHead(head=head, mount=random_frame(rng), axes=axes)
    except InputError:  # two random axes nearly parallel
        return
    q = np.column_stack(
        [rng.uniform(-2000, 2000, (25, len(axes))), head_joints(rng, 25, roll, 88.0)]
    )
    pose = s.fk(q)
    assert_same_pose(pose, slider_reference(s, q), 1e-8, 1e-9)
    res = s.ik(pose, reference=q)
    np.testing.assert_allclose(res.joints, q, atol=1e-7)
    assert res.miss.max() < MM and res.miss_deg.max() < DEG


def test_slider_off_its_line_is_unreachable_by_the_distance():
    s = SliderHead(head=PanTiltHead(nodal_offset=(0, 50, 0)))
    t = np.linspace(0, 1, 11)
    x = np.column_stack([t * 1000.0, np.zeros(11), np.zeros(11)])
    x[6:, 2] = 42.0  # from t = 0.6 s the camera is 42 mm above the rail's reach
    pose = pose_looking_at(x + [0, 50, 0], x + [0, 5000, 0])
    with pytest.raises(
        UnreachablePoseError,
        match=r"at t=0\.6000 s the slider .* misses by "
        r"42 mm",
    ) as err:
        solve_path(s, pose, t)
    assert err.value.miss == pytest.approx(42.0)
    assert "5 samples miss" in str(err.value)


def test_slider_refuses_parallel_axes_and_bad_shapes():
    with pytest.raises(InputError, match="parallel"):
        SliderHead(axes=((1, 0, 0), (2, 0, 0)))
    with pytest.raises(InputError, match="1 or 2 axes"):
        SliderHead(axes=((1, 0, 0), (0, 1, 0), (0, 0, 1)))
    with pytest.raises(InputError, match="joints"):
        SliderHead().fk(np.zeros((3, 4)))
    with pytest.raises(InputError, match="different joint names"):
        PanTiltHead(names=("a", "a"))


# --- jib ------------------------------------------------------------------------------------


def jib_reference(j: Jib, q: np.ndarray) -> Pose:
    nb = len(j.boom_names)
    length = j.arm_length + (q[:, 2] if j.telescopic else 0.0)
    boom = Rotation.from_euler("ZX", q[:, :2], degrees=True)
    tip = np.asarray(j.pivot) + boom.apply(np.column_stack([0 * length, length, 0 * length]))
    plat = Rotation.from_euler("Z", q[:, :1], degrees=True) if j.level else boom
    head = head_reference(j.head, q[:, nb:])
    base = Rotation.from_quat(j.mount.quat)
    return scipy_pose(
        j.mount.p + base.apply(tip + plat.apply(head.position)),
        base * plat * Rotation.from_quat(head.quat),
    )


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), level=st.booleans(), telescopic=st.booleans())
def test_jib_fk_and_round_trips(seed, level, telescopic):
    rng = np.random.default_rng(seed)
    head = PanTiltHead(
        mount=random_frame(rng, 200),
        tilt_height=rng.uniform(0, 150),
        nodal_offset=tuple(rng.uniform(-100, 100, 3)),
        roll=True,
    )
    j = Jib(
        head=head,
        mount=random_frame(rng),
        pivot=tuple(rng.uniform(-200, 200, 3)),
        arm_length=rng.uniform(1500, 5000),
        telescopic=telescopic,
        level=level,
    )
    n = 25
    cols = [rng.uniform(-180, 180, n), rng.uniform(-70, 70, n)]
    if telescopic:
        cols.append(rng.uniform(0, 1000, n))
    q = np.column_stack(cols + [head_joints(rng, n, True, 85.0)])
    pose = j.fk(q)
    assert_same_pose(pose, jib_reference(j, q), 1e-8, 1e-9)
    res = j.ik(pose, reference=q)
    np.testing.assert_allclose(res.joints, q, atol=1e-7)
    assert res.miss.max() < MM and res.miss_deg.max() < DEG


def test_jib_with_a_two_axis_head_and_a_fixed_arm_too_short():
    j = Jib(
        head=PanTiltHead(tilt_height=100, nodal_offset=(0, 80, 40)),
        pivot=(0, 0, 1500),
        arm_length=3000.0,
    )
    q = np.column_stack(
        [
            RNG.uniform(-180, 180, 10),
            RNG.uniform(-60, 60, 10),
            RNG.uniform(-180, 180, 10),
            RNG.uniform(-80, 80, 10),
        ]
    )
    res = j.ik(j.fk(q), reference=q)
    np.testing.assert_allclose(res.joints, q, atol=1e-8)
    far = j.fk([[0.0, 0.0, 0.0, 0.0]])
    pose = Pose(far.position + [0.0, 250.0, 0.0], far.quat)  # 250 mm beyond the arm's reach
    with pytest.raises(UnreachablePoseError, match="the jib cannot reach") as err:
        solve_path(j, pose)
    assert err.value.miss == pytest.approx(250.0, abs=1e-6)
    with pytest.raises(InputError, match="level platform"):
        Jib(head=PanTiltHead(), level=False)


def test_jib_boom_vertical_is_singular():
    j = Jib(head=PanTiltHead(roll=True), arm_length=2000.0)
    t = np.linspace(0, 1, 101)
    q = np.column_stack([10 * t, 80 + 15 * t, 0 * t, 0 * t, 0 * t])
    with pytest.raises(SingularPoseError, match="boom vertical"):
        solve_path(j, j.fk(q), t, seed=q[0])


# --- serial chain (DH) ----------------------------------------------------------------------


def dh_reference(arm: SerialChain, q: np.ndarray) -> Pose:
    """Rz(theta) Tz(d) Tx(a) Rx(alpha) as separate scipy rotations and translations."""
    out_p, out_r = [], []
    for row in q:
        R = Rotation.from_quat(arm.mount.quat)
        p = arm.mount.p.copy()
        for qi, (d, off, a, alpha), pr in zip(row, arm.dh, arm.prismatic, strict=True):
            theta = off + (0.0 if pr else qi)
            dd = d + (qi if pr else 0.0)
            R = R * Rotation.from_euler("z", theta, degrees=True)
            p = p + R.apply([0, 0, dd]) + R.apply([a, 0, 0])
            R = R * Rotation.from_euler("x", alpha, degrees=True)
        out_p.append(p + R.apply(arm.tool.p))
        out_r.append((R * Rotation.from_quat(arm.tool.quat)).as_quat())
    return Pose(np.array(out_p), np.array(out_r))


def test_ur5e_at_zero_is_the_published_pose_and_fk_matches_a_reference():
    arm = SerialChain.ur5e()
    np.testing.assert_allclose(arm.fk(np.zeros(6)).position[0], [-817.2, -232.9, 62.8], atol=1e-9)
    arm = SerialChain.ur5e(mount=random_frame(RNG), tool=random_frame(RNG, 150))
    q = RNG.uniform(-180, 180, (20, 6))
    assert_same_pose(arm.fk(q), dh_reference(arm, q), 1e-8, 1e-9)
    mixed = SerialChain(
        dh=((100, 0, 0, 90), (0, 90, 300, 0), (50, 0, 0, -90)), prismatic=(False, True, False)
    )
    q = np.column_stack(
        [RNG.uniform(-180, 180, 10), RNG.uniform(0, 400, 10), RNG.uniform(-180, 180, 10)]
    )
    assert_same_pose(mixed.fk(q), dh_reference(mixed, q), 1e-8, 1e-9)


def test_jacobian_matches_central_differences():
    arm = SerialChain.ur5e(tool=Frame((0, 0, 120), (0.5, 0.5, 0.5, 0.5)))
    q = RNG.uniform(-150, 150, (5, 6))
    J = arm.jacobian(q)
    h = 1e-5
    for i in range(6):
        e = np.eye(6)[i] * h
        a, b = arm.fk(q + e), arm.fk(q - e)
        dp = (a.position - b.position) / (2 * h)
        dr = (Rotation.from_quat(a.quat) * Rotation.from_quat(b.quat).inv()).as_rotvec() / (2 * h)
        np.testing.assert_allclose(J[:, :3, i], dp, atol=1e-5)
        np.testing.assert_allclose(J[:, 3:, i], dr, atol=1e-8)


def _ur_joints(rng, n):
    q = rng.uniform(-170, 170, (n, 6))
    q[:, 2] = np.sign(q[:, 2]) * rng.uniform(25, 150, n)  # elbow bent
    q[:, 4] = np.sign(q[:, 4]) * rng.uniform(25, 155, n)  # wrist away from aligned
    return q


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_serial_round_trips_from_a_nearby_seed(seed):
    rng = np.random.default_rng(seed)
    arm = SerialChain.ur5e(mount=random_frame(rng), tool=random_frame(rng, 150))
    q = _ur_joints(rng, 20)
    dist, _, _ = arm.singularity(q)
    q = q[dist > 3.0]
    pose = arm.fk(q)
    res = arm.ik(pose, reference=q + rng.normal(0, 3, q.shape))
    assert res.miss.max() < MM and res.miss_deg.max() < DEG
    np.testing.assert_allclose(res.joints, q, atol=1e-5)  # the seed's branch


def test_serial_path_keeps_its_elbow_and_wrist_configuration():
    arm = SerialChain.ur5e(tool=Frame((0, 0, 100)))
    t = np.linspace(0, 4, 801)
    base = np.array([20.0, -60.0, 90.0, -120.0, 70.0, 10.0])
    q = base + np.column_stack([40 * np.sin(t + i) for i in range(6)]) * [1, 0.5, 0.3, 0.5, 0.4, 1]
    sol = solve_path(arm, arm.fk(q), t, seed=base + np.array([2, -2, 2, -2, 2, -2.0]))
    np.testing.assert_allclose(sol.joints, q, atol=1e-5)
    assert sol.worst_miss[0] < MM and sol.worst_miss[1] < DEG
    # the other elbow: the same tool path, seeded elbow-down, stays elbow-down
    flipped = arm.ik(arm.fk(q[:1]), reference=[[base[0], -60 + 70, -90, -90, 70, 10]])
    assert flipped.miss[0] < MM and flipped.joints[0, 2] < -30
    other = solve_path(arm, arm.fk(q), t, seed=flipped.joints[0])
    assert np.all(other.joints[:, 2] < -10)
    assert other.worst_miss[0] < MM and other.worst_miss[1] < DEG


def test_serial_wrist_singularity_and_out_of_reach():
    arm = SerialChain.ur5e()
    t = np.linspace(0, 2, 201)
    q = np.column_stack([0 * t, -60 + 0 * t, 90 + 0 * t, -90 + 0 * t, 20 - 20 * t, 0 * t])
    with pytest.raises(SingularPoseError, match="Jacobian loses rank") as err:
        solve_path(arm, arm.fk(q), t, seed=q[0])
    assert err.value.time_s == pytest.approx(1.0, abs=0.02)  # wrist2 passes 0 at t = 1 s
    far = Pose([[3000.0, 0.0, 300.0]], [0, 0, 0, 1])
    with pytest.raises(UnreachablePoseError, match="the serial arm cannot reach") as err:
        solve_path(arm, far, [0.5], seed=[0, -60, 90, -90, 60, 0], singular_margin_deg=0)
    assert err.value.miss > 1000.0  # the UR5e reaches about 1 m from its shoulder


def test_path_inputs_are_checked():
    head = PanTiltHead()
    pose = head.fk(np.zeros((3, 2)))
    with pytest.raises(InputError, match="strictly increasing"):
        solve_path(head, pose, [0.0, 1.0, 1.0])
    with pytest.raises(InputError, match="3 poses"):
        solve_path(head, pose, [0.0, 1.0])
    with pytest.raises(InputError, match="reference"):
        head.ik(pose, reference=np.zeros((2, 2)))
    with pytest.raises(InputError, match="position"):
        Pose(np.zeros((3, 2)), [0, 0, 0, 1])
