"""Orientation numerics: quaternions, conversions (scipy as reference), OrientationCurve."""

from __future__ import annotations

import itertools
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation, Slerp

from motionpath.errors import InputError, OutOfRangeError
from motionpath.orientation import (
    FAMILIES,
    FRAMES,
    OrientationCurve,
    camera_view_axis,
    euler_from_quat,
    freed_from_pan_tilt_roll,
    freed_from_quat,
    matrix_from_quat,
    pan_tilt_roll_from_quat,
    quat_from_euler,
    quat_from_freed,
    quat_from_matrix,
    quat_from_pan_tilt_roll,
    quat_from_rotvec,
    rotvec_from_quat,
    unwrap_keys,
)
from motionpath.orientation import quaternion as qt
from motionpath.splines import build_curve

ORDERS = [
    "".join(s) for s in itertools.product("xyz", repeat=3) if s[0] != s[1] and s[1] != s[2]
]
ALL_ORDERS = ORDERS + [s.upper() for s in ORDERS]


def random_quats(n: int, seed: int) -> np.ndarray:
    return qt.normalize(np.random.default_rng(seed).normal(size=(n, 4)))


def random_keys(k: int, seed: int, max_step_rad: float = 2.5):
    """Key times and quats with consecutive rotations up to `max_step_rad` apart."""
    rng = np.random.default_rng(seed)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.2, 2.0, k - 1))])
    steps = rng.normal(size=(k - 1, 3))
    steps *= (rng.uniform(0.1, max_step_rad, k - 1) / np.linalg.norm(steps, axis=1))[:, None]
    q = [random_quats(1, seed)[0]]
    for r in steps:
        q.append(qt.multiply(q[-1], qt.exp(0.5 * r)))
    q = np.array(q)
    q[rng.uniform(size=k) < 0.3] *= -1  # arbitrary signs: the curve must canonicalize
    return t, q


def rotation_error(a: np.ndarray, b: np.ndarray) -> float:
    """Largest rotation angle (rad) between corresponding rows, sign-independent."""
    return float(qt.angle_between(a, b).max())


# ---- quaternion algebra -------------------------------------------------------------------


def test_multiply_and_rotate_match_scipy():
    p, q = random_quats(500, 1), random_quats(500, 2)
    v = np.random.default_rng(3).normal(size=(500, 3))
    expected = (Rotation.from_quat(p) * Rotation.from_quat(q)).as_matrix()
    assert np.abs(Rotation.from_quat(qt.multiply(p, q)).as_matrix() - expected).max() < 1e-14
    assert np.abs(qt.rotate(q, v) - Rotation.from_quat(q).apply(v)).max() < 1e-14
    ident = qt.multiply(q, qt.conjugate(q))
    assert np.abs(ident - qt.IDENTITY).max() < 1e-15


def test_exp_log_roundtrip_keeps_sign_also_near_zero_and_pi():
    q = random_quats(200, 4)
    special = np.array(
        [[0, 0, 0, 1.0], [0, 0, 0, -1.0], [1e-9, 0, 0, 1.0], [1e-9, 0, 0, -1.0],
         [0, 3e-5, 0, -1.0], [0, 0, 2e-4, 1.0]]
    )
    q = np.vstack([q, qt.normalize(special)])
    assert np.abs(qt.exp(qt.log(q)) - q).max() < 1e-15
    v = np.random.default_rng(5).normal(size=(100, 3)) * 1e-6
    assert np.abs(qt.log(qt.exp(v)) - v).max() < 1e-21


def test_shortest_arc_makes_consecutive_dots_nonnegative_and_keeps_rotations():
    q = random_quats(50, 6)
    s = qt.shortest_arc(q)
    assert np.all(np.einsum("ij,ij->i", s[1:], s[:-1]) >= 0)
    assert np.array_equal(s[0], q[0])
    assert rotation_error(s, q) < 1e-7  # same rotations (angle_between is ~sqrt(eps) exact)
    assert np.allclose(np.abs(s), np.abs(q), atol=0)


def test_slerp_matches_scipy():
    q0, q1 = qt.shortest_arc(random_quats(2, 7))
    u = np.linspace(0, 1, 101)
    ref = Slerp([0, 1], Rotation.from_quat([q0, q1]))(u).as_quat()
    assert rotation_error(qt.slerp(q0, q1, u), ref) < 1e-7
    assert np.abs(qt.canonical(qt.slerp(q0, q1, u)) - qt.canonical(ref)).max() < 1e-14


def test_scalar_first_edges():
    q = random_quats(3, 8)
    assert np.array_equal(qt.from_scalar_first(qt.to_scalar_first(q)), q)
    assert np.array_equal(qt.to_scalar_first([0.1, 0.2, 0.3, 0.9]), [0.9, 0.1, 0.2, 0.3])


def test_bad_quaternions_raise():
    with pytest.raises(InputError, match="zero norm"):
        qt.as_quats([[0, 0, 0, 0.0]])
    with pytest.raises(InputError, match=r"\(N, 4\)"):
        qt.as_quats([[1.0, 0, 0]])
    with pytest.raises(InputError, match="finite"):
        qt.as_quats([[np.nan, 0, 0, 1.0]])


# ---- conversions --------------------------------------------------------------------------


def test_rotvec_matrix_against_scipy_and_roundtrip():
    q = random_quats(1000, 9)
    ref = Rotation.from_quat(q)
    assert np.abs(rotvec_from_quat(q) - ref.as_rotvec()).max() < 1e-14
    assert np.abs(matrix_from_quat(q) - ref.as_matrix()).max() < 1e-15
    assert np.abs(quat_from_matrix(ref.as_matrix()) - qt.canonical(q)).max() < 1e-15
    assert np.abs(quat_from_rotvec(rotvec_from_quat(q)) - qt.canonical(q)).max() < 1e-12
    assert np.abs(quat_from_matrix(matrix_from_quat(q)) - qt.canonical(q)).max() < 1e-12
    r = np.random.default_rng(10).normal(size=(100, 3))
    r *= (np.random.default_rng(11).uniform(0, np.pi, 100) / np.linalg.norm(r, axis=1))[:, None]
    assert np.abs(rotvec_from_quat(quat_from_rotvec(r)) - r).max() < 1e-12


def test_matrix_rejects_non_rotation():
    with pytest.raises(InputError, match="not a rotation"):
        quat_from_matrix(np.diag([1.0, 1.0, -1.0]))


@pytest.mark.parametrize("seq", ALL_ORDERS)
def test_euler_all_orders_match_scipy_and_roundtrip(seq):
    q = random_quats(400, 12)
    ref = Rotation.from_quat(q).as_euler(seq)
    got = euler_from_quat(seq, q)
    assert np.abs(got - ref).max() < 1e-12
    assert np.abs(qt.canonical(quat_from_euler(seq, got)) - qt.canonical(q)).max() < 1e-12
    angles = np.random.default_rng(13).uniform(-3, 3, (400, 3))
    ref_q = Rotation.from_euler(seq, angles).as_quat()
    assert np.abs(qt.canonical(quat_from_euler(seq, angles)) - qt.canonical(ref_q)).max() < 1e-14
    assert np.abs(
        quat_from_euler(seq, np.degrees(angles), degrees=True)
        - quat_from_euler(seq, angles)
    ).max() < 1e-14


@pytest.mark.parametrize("seq", ALL_ORDERS)
def test_euler_gimbal_lock_like_scipy(seq):
    proper = seq[0] == seq[2]
    for middle in ([0.0, np.pi] if proper else [np.pi / 2, -np.pi / 2]):
        q = quat_from_euler(seq, [[0.3, middle, 0.5]])
        got = euler_from_quat(seq, q)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ref = Rotation.from_quat(q).as_euler(seq)
        assert np.abs(got - ref).max() < 1e-9
        assert rotation_error(quat_from_euler(seq, got), q) < 1e-7


def test_euler_order_validation():
    for bad in ("xyy", "XyZ", "abc", "xy", "ZZX"):
        with pytest.raises(InputError):
            quat_from_euler(bad, [[0, 0, 0.0]])


def test_camera_convention_is_intrinsic_zxy_and_means_what_the_docs_say():
    angles = np.random.default_rng(14).uniform(-170, 170, (200, 3))
    ref = Rotation.from_euler("ZXY", angles, degrees=True).as_quat()
    assert np.abs(qt.canonical(quat_from_pan_tilt_roll(angles)) - qt.canonical(ref)).max() < 1e-15
    view = camera_view_axis(quat_from_pan_tilt_roll([[0, 0, 0], [90, 0, 0], [0, 90, 0]]))
    assert np.allclose(view, [[0, 1, 0], [-1, 0, 0], [0, 0, 1]], atol=1e-15)  # +pan = left
    up = qt.rotate(quat_from_pan_tilt_roll([[0, 0, 90.0]]), [[0, 0, 1.0]])
    assert np.allclose(up, [[1, 0, 0]], atol=1e-15)  # +roll: top leans right (clockwise)
    angles[:, 1] = np.clip(angles[:, 1], -89, 89)
    back = pan_tilt_roll_from_quat(quat_from_pan_tilt_roll(angles))
    assert np.abs(back - angles).max() < 1e-12


def test_freed_conventions_and_roundtrip():
    # FreeD: positive pan is to the right, i.e. our negative pan.
    assert np.allclose(freed_from_pan_tilt_roll([[-30.0, 20.0, 5.0]]), [[30.0, 20.0, 5.0]])
    over = freed_from_pan_tilt_roll([[30.0, 120.0, 0.0]])
    assert over[0, 1] == pytest.approx(60.0) and abs(over[0, 0]) == pytest.approx(150.0)
    assert rotation_error(quat_from_freed(over), quat_from_pan_tilt_roll([[30, 120, 0.0]])) < 1e-7
    q = random_quats(500, 15)
    f = freed_from_quat(q)
    assert np.all((f[:, [0, 2]] >= -180) & (f[:, [0, 2]] < 180))
    assert np.all(np.abs(f[:, 1]) <= 90)
    assert np.abs(qt.canonical(quat_from_freed(f)) - qt.canonical(q)).max() < 1e-12


# ---- OrientationCurve ---------------------------------------------------------------------


def test_slerp_family_matches_scipy_slerp():
    t, q = random_keys(6, 16)
    curve = OrientationCurve(t, q, "slerp")
    ts = np.linspace(t[0], t[-1], 1001)
    ref = Slerp(t, Rotation.from_quat(q))(ts).as_quat()
    assert np.abs(qt.canonical(curve(ts)) - qt.canonical(ref)).max() < 1e-12


@pytest.mark.parametrize("family", FAMILIES)
def test_keys_reproduced_unit_norm_no_sign_flips(family):
    t, q = random_keys(7, 17)
    kw = {"tension": 0.2, "bias": -0.3, "continuity": 0.1} if family == "kochanek-bartels" else {}
    curve = OrientationCurve(t, q, family, **kw)
    assert np.abs(curve(t) - curve.quats).max() < 1e-14
    assert np.abs(qt.canonical(curve.quats) - qt.canonical(q)).max() < 1e-15
    dense = curve(np.linspace(t[0], t[-1], 5001))
    assert np.abs(np.linalg.norm(dense, axis=1) - 1).max() < 1e-14
    assert np.einsum("ij,ij->i", dense[1:], dense[:-1]).min() > 0.99


def test_shortest_arc_between_keys():
    yaw = np.radians([170.0, -170.0])
    q = quat_from_rotvec(np.outer(yaw, [0.0, 0.0, 1.0]))
    q[1] *= -1  # a sign that would send a naive slerp the long way
    curve = OrientationCurve([0.0, 1.0], q, "slerp")
    yaw_mid = euler_from_quat("zyx", curve([0.5]))[0, 0]
    assert abs(abs(np.degrees(yaw_mid)) - 180.0) < 1e-9  # through 180, not through 0
    omega = curve.angular_velocity([0.5])
    assert np.allclose(omega, [[0, 0, np.radians(20.0)]], atol=1e-12)


@pytest.mark.parametrize("family", FAMILIES)
def test_angular_velocity_and_acceleration_match_finite_differences(family):
    t, q = random_keys(6, 18)
    kw = {"tension": [0.1, -0.2, 0.3, 0, 0.2, 0], "bias": 0.25} if family == "kochanek-bartels" \
        else {}
    curve = OrientationCurve(t, q, family, **kw)
    # midpoints of segments, well inside them
    ts = np.concatenate([t[:-1] + f * np.diff(t) for f in (0.13, 0.5, 0.81)])
    h = 1e-5
    q_p, q_0, q_m = curve(ts + h), curve(ts), curve(ts - h)
    rv_p = rotvec_from_quat(qt.multiply(q_p, qt.conjugate(q_0)))
    rv_m = rotvec_from_quat(qt.multiply(q_m, qt.conjugate(q_0)))
    omega_fd = (rv_p - rv_m) / (2 * h)
    omega = curve.angular_velocity(ts)
    scale = np.abs(omega).max()
    assert np.abs(omega - omega_fd).max() < 1e-7 * scale
    body = curve.angular_velocity(ts, frame="body")
    assert np.abs(qt.rotate(q_0, body) - omega).max() < 1e-13 * scale
    alpha_fd = (curve.angular_velocity(ts + h) - curve.angular_velocity(ts - h)) / (2 * h)
    alpha = curve.angular_acceleration(ts)
    a_scale = max(np.abs(alpha).max(), 1.0)
    assert np.abs(alpha - alpha_fd).max() < 1e-5 * a_scale
    alpha_body = curve.angular_acceleration(ts, frame="body")
    assert np.abs(qt.rotate(q_0, alpha_body) - alpha).max() < 1e-12 * a_scale


@pytest.mark.parametrize("seed", [19, 20, 21])
def test_stencil_accuracy_claim_against_exact_bezier_rates(seed):
    """The squad derivative method, run on a Bezier curve whose rates are known exactly."""
    t, q = random_keys(6, seed, max_step_rad=3.1)
    curve = OrientationCurve(t, q, "kochanek-bartels", tension=0.3, bias=-0.4, continuity=0.2)
    k, u = curve._locate(np.linspace(t[0], t[-1], 3001))
    h = curve._seg["h"][k][:, None]
    omega, alpha = curve._body_rates(k, u)
    omega_s, alpha_s = curve._stencil_rates(k, u)
    assert np.abs(omega_s / h - omega).max() < 1e-11 * np.abs(omega).max()
    assert np.abs(alpha_s / h**2 - alpha).max() < 1e-8 * np.abs(alpha).max()


def key_jumps(curve: OrientationCurve) -> tuple[float, float]:
    """Largest jump of (omega, alpha) across the interior keys (and the seam if closed)."""
    n = curve.time_s.size - 1
    left = np.arange(0, n - 1)
    right = left + 1
    if curve.closed:
        left, right = np.r_[left, n - 1], np.r_[right, 0]
    w_l, a_l = curve._body_rates(left, np.ones(left.size))
    w_r, a_r = curve._body_rates(right, np.zeros(right.size))
    return float(np.abs(w_l - w_r).max()), float(np.abs(a_l - a_r).max())


@pytest.mark.parametrize(
    ("family", "kw", "c1"),
    [
        ("slerp", {}, False),
        ("catmull-rom", {}, True),
        ("kochanek-bartels", {"tension": 0.4, "bias": -0.3}, True),
        ("kochanek-bartels", {"continuity": 0.3}, False),
        ("squad", {}, True),
    ],
)
@pytest.mark.parametrize("closed", [False, True])
def test_continuity_class(family, kw, c1, closed):
    t, q = random_keys(7, 22)
    if closed:
        q[-1] = q[0]
    curve = OrientationCurve(t, q, family, closed=closed, **kw)
    omega_jump, alpha_jump = key_jumps(curve)
    if c1:
        assert omega_jump < 1e-9
    else:
        assert omega_jump > 1e-2
    if family != "slerp":  # slerp: alpha is 0 inside segments, an impulse at the keys
        assert alpha_jump > 1e-2  # none of them is C2


def test_squad_with_uniform_times_is_shoemakes():
    t = np.arange(5.0)
    _, q = random_keys(5, 23)
    q = qt.shortest_arc(q)
    curve = OrientationCurve(t, q, "squad")

    def inner(k):
        ahead = qt.log(qt.multiply(qt.conjugate(q[k]), q[k + 1]))
        behind = qt.log(qt.multiply(qt.conjugate(q[k]), q[k - 1]))
        return qt.multiply(q[k], qt.exp(-0.25 * (ahead + behind)))

    u = np.linspace(0, 1, 51)
    for k in (1, 2):  # segments with interior keys at both ends
        classic = qt.slerp(qt.slerp(q[k], q[k + 1], u), qt.slerp(inner(k), inner(k + 1), u),
                           2 * u * (1 - u))
        assert np.abs(curve(k + u) - classic).max() < 1e-14


@pytest.mark.parametrize("ends", ["natural", "clamped"])
@pytest.mark.parametrize("closed", [False, True])
def test_single_axis_bezier_equals_the_scalar_spline(ends, closed):
    """About one fixed axis rotations commute, so KB on quaternions must be the scalar KB of
    the angle: same tangents (chapter's Eq. 21, sign of c, non-uniform rule, ends), same curve."""
    rng = np.random.default_rng(24)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.3, 2.0, 6))])
    angle = np.cumsum(rng.uniform(-1.2, 1.2, 7))
    if closed:
        angle[-1] = angle[0]
    axis = np.array([0.48, -0.6, 0.64])
    q = quat_from_rotvec(angle[:, None] * axis)
    tcb = {"tension": rng.uniform(-.5, .5, 7), "continuity": rng.uniform(-.5, .5, 7),
           "bias": rng.uniform(-.5, .5, 7)}
    curve = OrientationCurve(t, q, "kochanek-bartels", closed=closed, ends=ends, **tcb)
    scalar = build_curve("kochanek-bartels", t, angle, closed=closed, ends=ends, **tcb)
    ts = np.linspace(t[0], t[-1], 997)
    expected = quat_from_rotvec(scalar(ts) * axis)
    assert np.abs(qt.canonical(curve(ts)) - qt.canonical(expected)).max() < 1e-12
    assert np.abs(curve.angular_velocity(ts) - scalar(ts, nu=1) * axis).max() < 1e-11
    assert np.abs(curve.angular_acceleration(ts) - scalar(ts, nu=2) * axis).max() < 1e-10


def test_closed_curve_is_c1_across_the_seam():
    t, q = random_keys(6, 25)
    q[-1] = -q[0]  # same rotation, other sign: allowed
    curve = OrientationCurve(t, q, "catmull-rom", closed=True)
    start = curve.angular_velocity([t[0]])
    end = curve._body_rates(np.array([t.size - 2]), np.array([1.0]))[0]
    assert np.abs(curve.angular_velocity([t[0]], frame="body") - end).max() < 1e-12
    assert np.abs(start).max() > 1e-3


def test_validation_errors():
    t, q = random_keys(4, 26)
    with pytest.raises(InputError, match="unknown orientation interpolation"):
        OrientationCurve(t, q, "bspline")
    with pytest.raises(InputError, match="only used by kochanek-bartels"):
        OrientationCurve(t, q, "catmull-rom", tension=0.5)
    with pytest.raises(InputError, match="one value per key"):
        OrientationCurve(t, q, "kochanek-bartels", bias=[0.1, 0.2])
    with pytest.raises(InputError, match="must end on the rotation"):
        OrientationCurve(t, q, "slerp", closed=True)
    with pytest.raises(InputError, match="strictly increasing"):
        OrientationCurve(t[::-1], q, "slerp")
    with pytest.raises(InputError, match="at least 2 keys"):
        OrientationCurve(t[:1], q[:1], "slerp")
    with pytest.raises(InputError, match="frame"):
        OrientationCurve(t, q, "slerp").angular_velocity([t[0]], frame="tool")
    curve = OrientationCurve(t, q, "squad")
    for bad in (t[0] - 1e-9, t[-1] + 1e-9, np.nan):
        with pytest.raises(OutOfRangeError, match="outside"):
            curve([bad])
        with pytest.raises(OutOfRangeError):
            curve.angular_acceleration([bad])


# ---- property tests -----------------------------------------------------------------------

unit_floats = st.floats(-1.0, 1.0, allow_nan=False)
quat_st = st.tuples(unit_floats, unit_floats, unit_floats, unit_floats).filter(
    lambda v: np.linalg.norm(v) > 0.1
)


@settings(max_examples=60, deadline=None)
@given(
    keys=st.lists(quat_st, min_size=2, max_size=6),
    steps=st.lists(st.floats(0.05, 5.0), min_size=5, max_size=5),
    family=st.sampled_from(FAMILIES),
    tcb=st.tuples(st.floats(-0.9, 0.9), st.floats(-0.9, 0.9), st.floats(-0.9, 0.9)),
)
@pytest.mark.slow  # over half a second: the slow run
def test_property_unit_norm_keys_and_no_sign_flips(keys, steps, family, tcb):
    q = np.array(keys)
    t = np.concatenate([[0.0], np.cumsum(steps[: len(keys) - 1])])
    kw = {}
    if family == "kochanek-bartels":
        kw = dict(zip(("tension", "continuity", "bias"), tcb, strict=True))
    curve = OrientationCurve(t, q, family, **kw)
    ts = np.linspace(t[0], t[-1], 2000)
    dense = curve(ts)
    assert np.abs(np.linalg.norm(dense, axis=1) - 1).max() < 1e-12
    assert np.abs(curve(t) - curve.quats).max() < 1e-12
    assert rotation_error(curve(t), qt.normalize(q)) < 1e-6  # sqrt(eps) resolution of the metric
    # consecutive samples stay on the same hemisphere: no sign flip, no jump
    assert np.einsum("ij,ij->i", dense[1:], dense[:-1]).min() > 0
    assert np.all(np.isfinite(curve.angular_velocity(ts)))
    assert np.all(np.isfinite(curve.angular_acceleration(ts)))


@settings(max_examples=100, deadline=None)
@given(st.lists(st.floats(-720, 720, allow_nan=False), min_size=1, max_size=20))
def test_property_unwrap_keys(values):
    v = np.array(values)
    out = unwrap_keys(v)
    assert out[0] == v[0]
    turns = (out - v) / 360.0
    assert np.allclose(turns, np.round(turns), atol=1e-9)
    assert np.all(np.abs(np.diff(out)) <= 180.0 + 1e-9)


def test_unwrap_keys_examples_and_spline_goes_the_short_way():
    assert np.array_equal(unwrap_keys([350.0, 10.0]), [350.0, 370.0])
    assert np.array_equal(unwrap_keys([10.0, 350.0, 20.0]), [10.0, -10.0, 20.0])
    assert np.array_equal(unwrap_keys([0.0, 180.0, 0.0, -180.0]), [0.0, 180.0, 0.0, -180.0])
    two = unwrap_keys(np.array([[350.0, 0.0], [10.0, 90.0]]))
    assert np.array_equal(two, [[350.0, 0.0], [370.0, 90.0]])
    curve = build_curve("catmull-rom", [0.0, 1.0], unwrap_keys([350.0, 10.0]))
    travel = curve(np.linspace(0, 1, 101))
    assert travel.max() - travel.min() == pytest.approx(20.0)
    with pytest.raises(InputError):
        unwrap_keys([[[1.0]]])


@pytest.mark.parametrize("family", FAMILIES)
def test_one_sided_rates_are_the_limits_of_the_rates_at_a_key(family):
    t, q = random_keys(5, 31)
    kw = {"tension": 0.2, "continuity": 0.5} if family == "kochanek-bartels" else {}
    curve = OrientationCurve(t, q, family, **kw)
    h = 1e-7
    for key in (1, 2, 3):
        for side, t_near in (("left", t[key] - h), ("right", t[key])):
            for frame in FRAMES:
                omega, alpha = curve.one_sided_rates(key, side, frame)
                assert omega.shape == alpha.shape == (3,)
                near_w = curve.angular_velocity([t_near], frame)[0]
                near_a = curve.angular_acceleration([t_near], frame)[0]
                scale = 1.0 + np.abs(near_a).max()
                assert np.abs(omega - near_w).max() < 1e-5 * (1.0 + np.abs(near_w).max())
                if family != "squad":  # the stencil's error is larger than h's effect
                    assert np.abs(alpha - near_a).max() < 1e-4 * scale
    right = curve.one_sided_rates(2, "right")
    np.testing.assert_array_equal(right[0], curve.angular_velocity([t[2]])[0])
    with pytest.raises(InputError, match="no segment on its left"):
        curve.one_sided_rates(0, "left")
    with pytest.raises(InputError, match="no segment on its right"):
        curve.one_sided_rates(4, "right")
    with pytest.raises(InputError, match="side"):
        curve.one_sided_rates(2, "up")
