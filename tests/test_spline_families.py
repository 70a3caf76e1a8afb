"""The family table: every name has one row, tangent rules go through the one Hermite core."""

import numpy as np
import pytest

from motionpath.errors import InputError
from motionpath.splines import FAMILIES, build_curve, hermite_curve
from motionpath.splines.families import FAMILY_RULES, Family, FamilyOptions
from motionpath.splines.tangents import (
    check_ends,
    check_keys,
    kochanek_bartels_velocities,
    natural_velocities,
)


def keys(seed=0, n=9, axes=2):
    rng = np.random.default_rng(seed)
    return np.cumsum(rng.uniform(0.1, 2.0, n)), rng.normal(size=(n, axes))


def test_the_table_is_the_list_of_families_in_order():
    assert tuple(FAMILY_RULES) == FAMILIES
    assert FAMILIES[:5] == ("natural", "hermite", "cardinal", "catmull-rom", "kochanek-bartels")
    for name, row in FAMILY_RULES.items():
        builds = (row.tangents, row.direct, row.shaped)
        assert sum(b is not None for b in builds) == 1, name
    assert FAMILY_RULES["linear"].tangents is None
    assert FAMILY_RULES["step"].tangents is None


@pytest.mark.parametrize("family", [f for f in FAMILIES if FAMILY_RULES[f].tangents])
@pytest.mark.parametrize("closed", [False, True])
def test_build_curve_is_the_hermite_core_with_the_rows_tangents(family, closed):
    t, p = keys(1)
    if closed:
        p[-1] = p[0]
    tcb = dict(tension=np.linspace(-0.5, 0.5, t.size), continuity=0.2, bias=-0.3)
    options = FamilyOptions(**tcb, closed=closed, ends="natural")
    v_out, v_in = FAMILY_RULES[family].tangents(t, p, options)
    expected = hermite_curve(t, p, v_out, v_in)
    curve = build_curve(family, t, p, **tcb, closed=closed, ends="natural")
    np.testing.assert_array_equal(curve.coeffs, expected.coeffs)
    np.testing.assert_array_equal(curve.breakpoints, expected.breakpoints)


def test_rules_read_only_their_own_options():
    t, p = keys(2)
    o = FamilyOptions(tension=0.4, continuity=0.3, bias=0.2, ends="clamped")
    kb = kochanek_bartels_velocities
    for name, args in [
        ("catmull-rom", (0.0, 0.0, 0.0)),
        ("cardinal", (0.4, 0.0, 0.0)),
        ("kochanek-bartels", (0.4, 0.3, 0.2)),
        ("hermite", (0.0, 0.0, 0.0)),  # no given velocities: all Catmull-Rom
    ]:
        got = FAMILY_RULES[name].tangents(t, p, o)
        want = kb(t, p, *args, False, "clamped")
        np.testing.assert_array_equal(got[0], want[0])
        np.testing.assert_array_equal(got[1], want[1])
    v_out, v_in = FAMILY_RULES["natural"].tangents(t, p, o)
    np.testing.assert_array_equal(v_out, natural_velocities(t, p, False, "clamped"))
    assert v_out is v_in


def test_hermite_takes_given_velocities_and_falls_back_where_nan():
    t, p = keys(3, n=4, axes=1)
    given = np.array([[1.0], [np.nan], [-2.0], [np.nan]])
    o = FamilyOptions(velocity_out=given, velocity_in=given)
    v_out, v_in = FAMILY_RULES["hermite"].tangents(t, p, o)
    cr_out, cr_in = kochanek_bartels_velocities(t, p, 0.0, 0.0, 0.0)
    np.testing.assert_array_equal(v_out[[0, 2]], given[[0, 2]])
    np.testing.assert_array_equal(v_out[[1, 3]], cr_out[[1, 3]])
    np.testing.assert_array_equal(v_in[[1, 3]], cr_in[[1, 3]])


def test_a_new_row_is_a_tangent_rule_and_nothing_else():
    """A family of our own (zero velocity at every key) through `Family.build`."""
    t, p = keys(4)

    def at_rest(t, p, options):
        return np.zeros_like(p), np.zeros_like(p)

    curve = Family(tangents=at_rest).build(t, p, FamilyOptions())
    np.testing.assert_allclose(curve(t), p, atol=1e-12)
    np.testing.assert_allclose(curve(t, 1), 0.0, atol=1e-12)


def test_public_validation_of_keys_and_ends():
    t, p = check_keys([0.0, 1.0, 2.0], [1.0, 2.0, 3.0])
    assert t.shape == (3,) and p.shape == (3, 1)
    with pytest.raises(InputError, match="strictly increasing"):
        check_keys([0.0, 0.0], [1.0, 2.0])
    with pytest.raises(InputError, match="a closed curve needs at least 3 keys"):
        check_keys([0.0, 1.0], [1.0, 1.0], closed=True)
    check_ends("natural")
    with pytest.raises(InputError, match="`ends` must be one of"):
        check_ends("free")
    with pytest.raises(InputError, match="unknown interpolation 'hyperbolic'"):
        build_curve("hyperbolic", t, p)
    with pytest.raises(InputError, match="`ends` can only be 'clamped'"):
        build_curve("bspline", np.arange(5.0), np.zeros(5), ends="natural")
