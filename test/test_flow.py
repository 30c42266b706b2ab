"""ISO 6358 flow with laminar branch: the closed-form properties of MODEL.md s.2."""

from hypothesis import given, settings
from hypothesis import strategies as st
from pneumatic_pwm_ctrl.core.plant.flow import mass_flow, RHO0, T0
import pytest

C, BCR, RLAM, T = 5e-9, 0.35, 0.999, 296.0
pressure = st.floats(1e4, 1e6)


def q(pu, pd):
    """Flow with the default valve."""
    return mass_flow(pu, pd, C, BCR, RLAM, T)


@given(pressure)
def test_zero_flow_at_equal_pressures(p):
    """No pressure difference, no flow."""
    assert q(p, p) == 0.0


@given(pressure, pressure)
def test_flow_reverses_with_the_pressure_difference(a, b):
    """Q(a, b) = -Q(b, a), and the flow runs from high to low pressure."""
    assert q(a, b) == pytest.approx(-q(b, a), rel=1e-12, abs=1e-18)
    if a > b:
        assert q(a, b) > 0.0


@given(pressure, st.floats(0.0, 1.0))
def test_choked_flow_does_not_depend_on_the_downstream_pressure(pu, frac):
    """Below the critical ratio Q = C rho0 pu sqrt(T0/T) whatever pd is."""
    pd = frac * BCR * pu
    expected = C * RHO0 * pu * (T0 / T) ** 0.5
    assert q(pu, pd) == pytest.approx(expected, rel=1e-12)
    assert q(pu, 0.5 * pd) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize('ratio', [BCR, RLAM])
def test_continuous_at_the_break_points(ratio):
    """The jump across b_cr and r_lam vanishes with the gap: no step, only slope."""
    pu = 3e5

    def gap(eps):
        return abs(q(pu, pu * (ratio - eps)) - q(pu, pu * (ratio + eps)))

    assert gap(1e-9) < 1e-4 * q(pu, pu * ratio)
    assert gap(1e-10) < 0.2 * gap(1e-8) + 1e-18


def test_laminar_branch_is_linear_in_the_pressure_difference():
    """Above r_lam the flow is proportional to pu - pd, with a slope free of pu."""
    for pu in (1.5e5, 3e5, 6e5):
        d1, d2 = 1e-5 * pu, 4e-5 * pu
        assert q(pu, pu - d2) / q(pu, pu - d1) == pytest.approx(4.0, rel=1e-9)
    slope_a = q(2e5, 2e5 - 10.0) / 10.0
    slope_b = q(5e5, 5e5 - 10.0) / 10.0
    assert slope_a == pytest.approx(slope_b, rel=1e-12)


@settings(max_examples=200)
@given(pressure, st.floats(0.0, 0.999999))
def test_flow_decreases_monotonically_as_downstream_pressure_rises(pu, r):
    """Monotone in pd for a fixed pu: more back pressure, less flow."""
    assert q(pu, r * pu) >= q(pu, min(r * pu * 1.001, pu)) - 1e-18
