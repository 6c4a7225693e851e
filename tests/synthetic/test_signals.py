"""Known answers of the synthetic run model (pipeline.synthetic.signals)."""
import numpy as np
import pytest

from pipeline.physics import G_M_S2, froude_number, mixture_density
from pipeline.synthetic import signals as sg

X_B = 2.50
Z1 = 0.015
H_BARRIER = 0.30


@pytest.fixture(scope="module")
def front():
    return sg.Front(barrier_x_m=X_B, velocity_m_s=2.2, deceleration_m_s2=0.9)


@pytest.fixture(scope="module")
def load(front):
    """A check-dam run at Cs = 0.4: h = 0.035 m, v = 2.2 m/s, rho = 1660 kg/m^3."""
    t_a, h, rho, v = front.arrival_time_s, 0.035, 1660.0, front.velocity_m_s
    runup = 5.6 * h
    face = sg.FaceHeight(t_a, runup, 0.15, sg.rise_exponent_for(h, 0.004, runup, 0.15), 0.75 * runup, 0.4)
    return sg.solve_face_load(
        face, p_peak_pa=2.0 * rho * v**2, f_peak_n_per_m=4.5 * rho * v**2 * h, lowest_sensor_m=Z1,
        barrier_height_m=H_BARRIER, spike_time_s=0.004, dynamic_time_s=0.09,
        static_gradient_pa_m=0.8 * rho * G_M_S2 * np.cos(np.radians(20.0)), t_end_s=t_a + 2.3,
    )


def test_front_hits_the_barrier_at_arrival_with_the_frontal_velocity(front):
    t_a = front.arrival_time_s
    assert sg.front_position(np.array([0.0]), front)[0] == 0.0
    assert sg.front_position(np.array([t_a]), front)[0] == pytest.approx(X_B, rel=1e-14)
    assert sg.front_velocity(np.array([t_a]), front)[0] == pytest.approx(2.2, rel=1e-14)
    eps = 1e-6  # the analytic velocity is the derivative of the position
    x = sg.front_position(np.array([t_a - 2 * eps, t_a - eps]), front)
    assert (x[1] - x[0]) / eps == pytest.approx(2.2, rel=1e-5)
    assert sg.front_position(np.array([t_a + 1.0]), front)[0] == pytest.approx(X_B)  # stopped at the face
    assert sg.front_position(np.array([sg.passage_time(2.3, front)]), front)[0] == pytest.approx(2.3, rel=1e-14)


def test_quadratic_fit_of_the_front_upstream_recovers_v(front):
    # README, Reduction: v from a fit of x_f(t) over a window upstream of the barrier
    t_a = front.arrival_time_s
    t = np.linspace(t_a - 0.3, t_a, 50)
    coef = np.polyfit(t - t_a, sg.front_position(t, front), 2)
    assert coef[1] == pytest.approx(2.2, rel=1e-9)


def test_shock_speed_satisfies_the_mass_balance():
    v, h0, h1, b_open, a_u = 2.0, 0.035, 0.07, 0.3, 0.6
    s = sg.shock_speed(v, h0, h1, b_open, a_u)
    # reference paper eq. 3 with rho equal, u1 = 0, h2 = h1, u2 = alpha_u u0
    assert h0 * (v + s) == pytest.approx((1 - b_open) * h1 * s + b_open * h1 * (a_u * v + s), rel=1e-12)
    assert sg.shock_speed(v, h0, h1, 0.0, a_u) == pytest.approx(v * h0 / (h1 - h0))
    with pytest.raises(ValueError):
        sg.shock_speed(v, h0, h1, 1.0, 1.0)  # A B alpha_u >= 1: no upstream shock


def test_depth_peaks_at_h_before_the_shock_then_plateaus_at_h1():
    depth = sg.DepthHistory(
        depth_m=0.035, front_passage_s=0.85, peak_delay_s=0.04, surge_exponent=0.3, shock_arrival_s=1.05,
        shock_depth_m=0.07, shock_rise_s=0.015, residual_depth_m=0.05, drain_start_s=1.5, drain_time_s=0.6,
    )
    t_peak, h_max = sg.refined_max(lambda t: sg.approach_depth(t, depth), 0.0, depth.shock_arrival_s)
    assert h_max == pytest.approx(0.035, rel=1e-12)
    assert t_peak == pytest.approx(depth.peak_time_s, abs=1e-6)
    assert sg.approach_depth(np.array([0.8]), depth)[0] == 0.0  # before the front
    plateau = sg.approach_depth(np.linspace(1.07, 1.5, 50), depth)
    assert np.allclose(plateau, 0.07, rtol=1e-12)
    assert sg.approach_depth(np.array([3.0]), depth)[0] == pytest.approx(0.05)


def test_the_lowest_sensors_maximum_is_the_frontal_spike_at_alpha1(load):
    t_a = load.face.arrival_time_s
    target = 2.0 * 1660.0 * 2.2**2
    t_peak, p_peak = sg.frontal_peak(load, Z1)
    assert p_peak == pytest.approx(target, rel=1e-9)
    assert 0.0 < t_peak - t_a < 0.015  # a few ms after impact
    t = np.linspace(t_a - 0.1, t_a + 2.3, 200001)
    p = sg.face_pressure(Z1, t, load)
    assert p.max() <= p_peak * (1 + 1e-12)
    assert abs(t[np.argmax(p)] - t_peak) < 1e-4  # the global maximum is the frontal one
    assert sg.sustained_peak(load, Z1, t_a + 2.3)[1] < 0.85 * p_peak  # unambiguous
    assert np.all(sg.face_pressure(Z1, np.linspace(0, t_a, 100), load) == 0.0)


def test_force_peak_is_alpha2(load):
    t_a = load.face.arrival_time_s
    _, f_peak = sg.force_peak(load, H_BARRIER, t_a + 2.3)
    assert f_peak == pytest.approx(4.5 * 1660.0 * 2.2**2 * 0.035, rel=1e-9)
    t = np.linspace(t_a, t_a + 2.3, 100001)
    assert sg.force_per_width(t, load, H_BARRIER).max() <= f_peak * (1 + 1e-12)


@pytest.mark.parametrize("barrier_height_m", [H_BARRIER, 0.12])  # 0.12 m: material over the crest
def test_closed_form_force_equals_the_integrated_profile(load, barrier_height_m):
    t = load.face.arrival_time_s + np.array([0.002, 0.004, 0.03, 0.09, 0.15, 0.4, 2.0])
    z = np.linspace(0.0, barrier_height_m, 200001)
    p = sg.face_pressure(z[:, None], t[None, :], load)
    numeric = np.trapezoid(p, z, axis=0)
    assert np.allclose(sg.force_per_width(t, load, barrier_height_m), numeric, rtol=1e-7)
    eta = sg.face_height(t, load.face)
    assert (eta > 0.12).any()  # the trapezium branch is exercised


def test_runup_is_the_maximum_face_height(load):
    face = load.face
    t_r, runup = sg.refined_max(lambda t: sg.face_height(t, face), face.arrival_time_s, face.arrival_time_s + 2)
    assert runup == pytest.approx(face.runup_m, rel=1e-12)
    assert t_r == pytest.approx(face.arrival_time_s + face.runup_time_s, abs=2e-3)  # a flat top
    assert sg.face_height(np.array([face.arrival_time_s + 5.0]), face)[0] == pytest.approx(face.deposit_m)
    # the face is covered to the flow depth when the spike peaks
    assert sg.face_height(np.array([face.arrival_time_s + 0.004]), face)[0] == pytest.approx(0.035)


def test_basal_stress_and_pore_pressure_follow_the_depth():
    h = np.array([0.0, 0.035, 0.07])
    sigma = sg.basal_normal_stress(h, 1660.0, 20.0)
    assert np.allclose(sigma, 1660.0 * 9.81 * np.cos(np.radians(20.0)) * h)
    ratio = sg.PorePressureRatio(0.3, 0.84, 0.6, 0.85, 0.15, 1.5, 0.8)
    t = np.linspace(0.0, 10.0, 1001)
    lam = sg.pore_pressure_ratio(t, ratio)
    assert np.all(lam[t < 0.85] == 0.0) and np.all((lam >= 0.0) & (lam < 1.0))
    assert lam[-1] == pytest.approx(0.6, abs=1e-3)  # excess pore pressure dissipated
    assert np.allclose(sg.pore_pressure(sigma, [0.5, 0.5, 0.5]), 0.5 * sigma)


def test_noise_free_readings_are_exact_and_noise_is_reproducible():
    value = np.linspace(0.0, 20000.0, 1001)
    raw = sg.raw_reading(value, gain=9950.0, offset=-4975.0, baseline_drift=37.0)
    assert np.allclose(9950.0 * raw - 4975.0, value + 37.0, rtol=0, atol=1e-9)
    assert np.array_equal(raw, sg.raw_reading(value, gain=9950.0, offset=-4975.0, baseline_drift=37.0))
    noisy = [sg.raw_reading(value, gain=9950.0, offset=-4975.0, noise_std=30.0, rng=np.random.default_rng(s))
             for s in (1, 1, 2)]
    assert np.array_equal(noisy[0], noisy[1]) and not np.array_equal(noisy[0], noisy[2])
    assert np.std(9950.0 * noisy[0] - 4975.0 - value) == pytest.approx(30.0, rel=0.1)
    with pytest.raises(ValueError):
        sg.raw_reading(value, gain=1.0, offset=0.0, noise_std=1.0)


def test_trigger_steps_at_gate_opening():
    assert np.array_equal(sg.trigger_voltage(np.array([-1e-4, 0.0, 1e-4]), 5.0), [0.0, 5.0, 5.0])


def test_trigger_pulse_falls_at_its_end():
    t = np.array([-1e-4, 0.0, 1e-4, 1.3 - 1e-4, 1.3, 1.3 + 1e-4])
    assert np.array_equal(sg.trigger_voltage(t, 5.0, fall_s=1.3), [0.0, 5.0, 5.0, 5.0, 0.0, 0.0])


def test_design_coefficients_follow_fig3():
    for cs, drop in ((0.4, 0.23), (0.6, 0.35)):
        flat = sg.alpha2_design(cs, 0.0)
        # flat up to b/Dmax = 1.8 (check dams included), the stated drop by 3.6, flat beyond
        assert sg.alpha2_design(cs, 1.2) == flat == sg.alpha2_design(cs, 1.8)
        assert sg.alpha2_design(cs, 3.6) == pytest.approx(flat * (1 - drop), rel=1e-12)
        assert sg.alpha2_design(cs, 5.0) == sg.alpha2_design(cs, 3.6)
        assert sg.alpha2_design(cs, 1.8) > sg.alpha2_design(cs, 2.0) > sg.alpha2_design(cs, 3.0) > sg.alpha2_design(cs, 3.6)
        assert sg.alpha2_design(cs, 5.0) > sg.alpha1_design(cs)  # alpha2 > alpha1 (static load included)
    assert sg.alpha1_design(0.4) > sg.alpha1_design(0.6)  # inertial dilute flows hit harder
    with pytest.raises(ValueError):
        sg.alpha1_design(0.5)


def test_froude_and_bulk_density_definitions():
    assert froude_number(2.0, 0.04, 0.0) == pytest.approx(2.0 / np.sqrt(9.81 * 0.04))
    assert mixture_density(0.6, 2650.0, 1000.0) == pytest.approx(1990.0)
