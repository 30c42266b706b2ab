"""Control laws: MBC algebra (eqs. 11-18), SC and force regions, filters."""

import numpy as np
from pneumatic_pwm_ctrl.core.laws.force import ForceController
from pneumatic_pwm_ctrl.core.laws.mapping import PRESSURISING, VENTING
from pneumatic_pwm_ctrl.core.laws.model import ActuatorModel, mode_jerks
from pneumatic_pwm_ctrl.core.laws.position import MBCController, region_mode, SwitchedController
from pneumatic_pwm_ctrl.core.laws.signals import Butterworth2
from pneumatic_pwm_ctrl.core.params import ForceParams, MBCParams, SCParams
from pneumatic_pwm_ctrl.core.plant.cylinder import Measurement
import pytest
from scipy.signal import butter, lfilter, lfilter_zi


def meas(y=0.0, p_p=2e5, p_n=2e5, force=0.0):
    """Build a measurement record with the given readings."""
    return Measurement(0.0, y, p_p, p_n, force, 0.0, 0.0)


def exact_state(ctrl, v, a):
    """Replace the estimator with exact derivatives (v, a)."""
    ctrl.surface.estimator = lambda t, y, pp, pn, f: (v, a)


def test_mbc_closed_loop_has_characteristic_polynomial_s_plus_w_cubed():
    """With K = 0 the averaged jerk is y_d''' - 3w e'' - 3w^2 e' - w^3 e: poles at -w."""
    w = 60.0
    ctrl = MBCController(7, MBCParams(omega=w, alpha=0.0, beta_gm=1.0, eta=0.0))
    rng = np.random.default_rng(0)
    rows, jerks = [], []
    for _ in range(30):
        e0, e1, e2 = rng.normal(0, [1e-4, 1e-3, 1e-2])
        exact_state(ctrl, e1, e2)
        out = ctrl.step(0.0, meas(y=e0), (0.0, 0.0, 0.0, 0.0))
        act = ctrl.surface.model.evaluate(e0, e1, e2, 2e5, 2e5)
        assert abs(out.u) < 1.0
        jerks.append(sum(d * f for d, f in zip(out.duty, mode_jerks(act))))
        rows.append([e0, e1, e2])
    coef, *_ = np.linalg.lstsq(np.array(rows), np.array(jerks), rcond=None)
    # e''' + 3w e'' + 3w^2 e' + w^3 e = 0
    assert coef == pytest.approx([-w ** 3, -3 * w ** 2, -3 * w], rel=1e-6)
    roots = np.roots([1.0, -coef[2], -coef[1], -coef[0]])
    assert np.allclose(roots, -w, atol=1e-2 * w)


def test_mbc_robust_term_pushes_s_toward_zero():
    """The robustness gain K (eq. 18) moves the jerk against s: s' <= -eta sgn(s)."""
    ctrl = MBCController(3, MBCParams(alpha=0.1, beta_gm=1.1, eta=100.0))
    exact_state(ctrl, 0.0, 0.0)
    up = ctrl.step(0.0, meas(y=1e-5), (0.0, 0.0, 0.0, 0.0))   # s > 0, tiny error
    assert up.s > 0 and up.u < 0
    ctrl2 = MBCController(3, MBCParams())
    exact_state(ctrl2, 0.0, 0.0)
    dn = ctrl2.step(0.0, meas(y=-1e-5), (0.0, 0.0, 0.0, 0.0))
    assert dn.s < 0 and dn.u > 0


def test_mbc_saturates_and_boundary_layer_softens():
    """Large errors clip u to +-1; a boundary layer scales the switching term."""
    big = MBCController(7)
    exact_state(big, 0.0, 0.0)
    assert big.step(0.0, meas(y=0.03), (0.0, 0, 0, 0)).u == -1.0
    hard, soft = MBCController(7), MBCController(7, MBCParams(boundary_layer=1e6))
    for c in (hard, soft):
        exact_state(c, 0.0, 0.0)
    uh = hard.step(0.0, meas(y=1e-6), (0.0, 0, 0, 0)).u
    us = soft.step(0.0, meas(y=1e-6), (0.0, 0, 0, 0)).u
    assert abs(us) < abs(uh)


def test_anti_windup_holds_the_integral_while_saturated():
    """With anti_windup the integral stops growing once u saturates toward the target."""
    res = {}
    for aw in (False, True):
        c = MBCController(7, MBCParams(anti_windup=aw))
        exact_state(c, 0.0, 0.0)
        for k in range(50):
            c.step(k * 0.002, meas(y=-0.02, p_p=2.95e5, p_n=1.05e5), (0.0, 0, 0, 0))
        res[aw] = c.surface.integral
    assert res[False] < -1e-3
    assert abs(res[True]) < 0.1 * abs(res[False])


@pytest.mark.parametrize('s,profile,mode', [
    (100.0, PRESSURISING, 7), (20.0, PRESSURISING, 5), (20.0, VENTING, 3), (1.0, 0, 1),
    (-1.0, 0, 1), (-20.0, PRESSURISING, 2), (-20.0, VENTING, 4), (-100.0, 0, 6)])
def test_table_xii_regions_7_modes(s, profile, mode):
    """Regions of s: > beta M7, (eps, beta] M5|M3, |s| <= eps M1, [-beta, -eps) M2|M4."""
    assert region_mode(s, 5.0, 50.0, 7, profile) == mode


def test_3_mode_regions():
    """SC3 / 3-mode force: M7 / M1 / M6."""
    assert [region_mode(s, 5.0, 50.0, 3, 0) for s in (6.0, 0.0, -6.0)] == [7, 1, 6]


def test_switched_controller_picks_by_e1():
    """SC7 half modes: pressurise when E1 > 0 (low pressure sum), vent otherwise."""
    c = SwitchedController(7, SCParams(epsilon=1.0, beta=1e6))
    exact_state(c, 0.0, 0.0)
    out = c.step(0.0, meas(y=1e-3, p_p=1.5e5, p_n=1.5e5), (0.0, 0, 0, 0))
    assert out.duty[4] == 1.0   # M5
    c2 = SwitchedController(7, SCParams(epsilon=1.0, beta=1e6))
    exact_state(c2, 0.0, 0.0)
    out2 = c2.step(0.0, meas(y=1e-3, p_p=2.5e5, p_n=2.5e5), (0.0, 0, 0, 0))
    assert out2.duty[2] == 1.0  # M3


def test_force_law_reduces_force_when_above_the_target():
    """e_f > 0 (tau above tau_d) gives s_f > 0 and a mode that lowers tau (M7/M3/M5)."""
    model = ActuatorModel()
    f = ForceController(7, ForceParams(force_source='pressures'))
    m = meas(p_p=2.5e5, p_n=1.5e5)
    tau = model.actuator_force(m.p_p, m.p_n)
    out = None
    for k in range(200):
        out = f.step(k * 0.002, m, tau - 5.0)
    assert out.s > 0
    assert np.argmax(out.duty) + 1 in (7, 3, 5)
    g = ForceController(3, ForceParams(force_source='pressures'))
    for k in range(200):
        out = g.step(k * 0.002, m, tau + 5.0)
    assert np.argmax(out.duty) + 1 == 6


def test_force_law_on_the_load_cell_controls_the_hand_force():
    """Default source: tau = -F_load (force on the hand); above tau_d -> M7 side."""
    f = ForceController(3)
    out = None
    for k in range(200):
        out = f.step(k * 0.002, meas(force=-10.0), 5.0)     # pushes the hand with 10 N
    assert out.s > 0 and np.argmax(out.duty) + 1 == 7
    g = ForceController(3)
    for k in range(200):
        out = g.step(k * 0.002, meas(force=-1.0), 5.0)
    assert out.s < 0 and np.argmax(out.duty) + 1 == 6


def test_butterworth_matches_scipy_lfilter():
    """The streaming filter equals scipy.signal.lfilter with a steady-state start."""
    fs, fc = 500.0, 10.0
    x = np.random.default_rng(1).normal(size=500) + 3.0
    f = Butterworth2(fc, fs)
    out = np.array([f(v) for v in x])
    b, a = butter(2, fc, fs=fs)
    ref, _ = lfilter(b, a, x, zi=lfilter_zi(b, a) * x[0])
    assert out == pytest.approx(ref, rel=1e-10, abs=1e-12)
