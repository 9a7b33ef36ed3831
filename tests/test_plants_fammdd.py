"""Tests of the PyBullet model of the FAMMDD robot (ddmrc.plants.fammdd, T §2.5) and its diagrams."""

import numpy as np
import pytest

import ddmrc
from ddmrc import plants, signals, structures, systems
from ddmrc.exceptions import InputError
from ddmrc.plants import fammdd as F
from ddmrc.plants import fammdd_diagrams as FD

pytest.importorskip("pybullet")


@pytest.fixture(scope="module")
def short_experiment():
    """K_alpha in the loop, PRBS of period 2047 (amplitude 0.24), the robot moving (alpha_d 0.6 rad), 5 periods.

    With P periods the harmonics of alpha_d (friction makes them) fall on the excited lines every P-th
    harmonic, so the lowest lines are disturbed in a short record; the slope is fitted from 5 rad/s on.
    """
    return F.tuning_experiment(F.initial_controller(), periods=5, nbits=11, memory=False, seed=3)


def _frf(exp):
    w, H = signals.frf_periodic(exp.u2, exp.y, exp.period)
    return w / exp.Ts, H


def test_frf_first_antiresonance_and_double_integrator(short_experiment):
    w, H = _frf(short_experiment)
    band = (w > 80) & (w < 250)
    # anti-resonance: minimum of |G| w^2 (the double integrator taken out); resonance: its maximum
    g2 = np.abs(H[band]) * w[band] ** 2
    w_anti, w_res = w[band][np.argmin(g2)], w[band][np.argmax(g2)]
    assert 120 < w_anti < 180
    assert w_anti < w_res < 200
    low = (w > 5) & (w < 50)
    slope = np.polyfit(np.log10(w[low]), 20 * np.log10(np.abs(H[low])), 1)[0]
    assert slope == pytest.approx(-40, abs=2.0)


def test_frf_matches_linearization_without_friction():
    P = F.FammddParameters(coulomb_friction=0.0, encoder_counts=0, encoder_noise=0.0)
    exp = F.tuning_experiment(F.initial_controller(P), params=P, periods=2, nbits=10, reference_amplitude=0.0,
                              memory=False)
    w, H = _frf(exp)
    Hl = F.frequency_response(F.linearized_ss(P), w * P.Ts)
    err = np.abs(H / Hl - 1)
    assert np.max(err[w < 100]) < 0.01            # rigid body: the ZOH input is integrated exactly
    assert np.median(err[(w > 100) & (w < 600)]) < 0.03
    # the TF and the state-space linearisations agree
    Ht = systems.freqresp(F.linearized(P), w * P.Ts)
    assert np.max(np.abs(Ht / Hl - 1)[w < 1000]) < 1e-6


def test_modes_documented():
    res, anti = F.FammddParameters().modes()
    assert res[0] == pytest.approx(155.0, rel=1e-6)        # calibrated frame resonance (T's notch)
    assert 120 < anti[0] < 135
    assert res[1] > 500 and anti[1] > 500                  # second pair above P's 10-500 rad/s fit range


def test_closed_chain_keeps_constraint():
    robot = F.FammddRobot()
    robot.reset(seed=1)
    K = plants.LTIFilter.from_tf(F.initial_controller())
    r = signals.prbs(12, 1, amplitude=0.24)
    ref = F.reference_signal(12000, 3, 4095)
    y, errs, dl = 0.0, [], []
    l0 = robot.wrist_distance()
    for t in range(12000):
        u = K.step(ref[t] - y) + r[t % r.size]
        y = robot.step(u)
        if t % 1500 == 0:
            errs.append(robot.constraint_error())
            dl.append(robot.wrist_distance() - l0)
    assert max(errs) < 1e-6                                 # metres: the five-bar stays closed
    assert max(np.abs(dl)) < 1e-3                           # K_l~ holds the wrist distance
    assert abs(robot.alpha_true[0]) > 0.1                   # while the arm turns


def test_change_of_variables_decouples_at_nominal_pose():
    # no friction, K_l~ off: a push on u_k1 turns the arm; l~ moves only through the centrifugal terms,
    # which are even in the push, so the odd part of its response (the linear coupling) vanishes
    P = F.FammddParameters(coulomb_friction=0.0, encoder_counts=0, encoder_noise=0.0, ltilde_kp=0.0,
                           ltilde_kd=0.0)
    out = []
    for u in (0.3, -0.3):
        robot = F.FammddRobot(P)
        robot.reset()
        for _ in range(30):
            robot.step(u)
        out.append(robot.alpha_true)
    a = 0.5 * (out[0][0] - out[1][0])
    coupling = 0.5 * (out[0][1] - out[1][1])
    assert abs(a) > 1e-3
    assert abs(coupling) < 1e-7 * abs(a)
    assert abs(out[0][1] - P.nominal_ltilde) < 1e-2 * abs(a)          # the (even) centrifugal part is small
    # with K_l~ on, a change of the l~ set point moves l~ and leaves alpha alone
    robot = F.FammddRobot(F.FammddParameters(coulomb_friction=0.0, encoder_counts=0, encoder_noise=0.0))
    robot.reset()
    robot.ltilde_ref += 0.01
    for _ in range(300):
        robot.step(0.0)
    a, lt = robot.alpha_true
    assert lt - 1.0 == pytest.approx(0.01, rel=0.05)
    assert abs(a) < 1e-6 * 0.01


def test_deterministic_for_a_seed():
    K = F.initial_controller()
    e1 = F.tuning_experiment(K, periods=2, nbits=8, memory=False, seed=5)
    e2 = F.tuning_experiment(K, periods=2, nbits=8, memory=False, seed=5)
    e3 = F.tuning_experiment(K, periods=2, nbits=8, memory=False, seed=6)
    assert np.array_equal(e1.y, e2.y)
    assert not np.array_equal(e1.y, e3.y)
    assert e1.closed_loop and e1.period == 255 and e1.N == 510


def test_experiment_cache(tmp_path):
    K = F.initial_controller()
    a = F.tuning_experiment(K, periods=2, nbits=7, memory=str(tmp_path), seed=2)
    b = F.tuning_experiment(K, periods=2, nbits=7, memory=str(tmp_path), seed=2)
    assert np.array_equal(a.y, b.y) and np.array_equal(a.u1, b.u1)
    c = F.tuning_experiment(K, periods=2, nbits=7, memory=str(tmp_path), seed=2, amplitude=0.2)
    assert not np.array_equal(a.y, c.y)                     # every parameter is in the key


def test_library_closed_loop_experiment_runs_on_the_robot():
    robot = F.FammddRobot()
    r = signals.prbs(7, 3, amplitude=0.24)
    exp = plants.closed_loop_experiment(robot, F.initial_controller(), r, period=127, warmup_periods=1, seed=0)
    assert exp.closed_loop and np.all(np.isfinite(exp.y))


def test_reference_between_the_excited_lines():
    f, m = F.reference_frequency(150)
    assert m == 151 and f == pytest.approx(0.2458, abs=1e-4)
    for periods in (2, 7, 30, 50, 150):
        _, m = F.reference_frequency(periods)
        assert np.gcd(m, periods) == 1
    with pytest.raises(InputError):
        F.reference_frequency(1)


def test_wrist_distance_and_inverse():
    for lt in (0.4, 1.0, 1.4):
        assert F.ltilde_of_distance(float(F.wrist_distance(lt))) == pytest.approx(lt, abs=1e-10)
    assert float(F.wrist_distance(1.0)) == pytest.approx(0.4148, abs=1e-4)


def test_linkage_inertia_matches_pybullet_mass_matrix():
    import pybullet as pb
    robot = F.FammddRobot()
    JL, JD = robot.params.linkage_inertia()
    # PyBullet's mass matrix of the tree at the nominal pose; closing the chain projects it on the two
    # upper-arm angles (the elbows follow from the closure)
    q, _ = robot.joint_states()
    Mq = np.array(pb.calculateMassMatrix(robot._body, list(q), physicsClientId=robot._cid))
    P = robot.params
    lt = P.nominal_ltilde
    h = 1e-6
    # Jacobian of the joint coordinates wrt (beta1, beta2) with frame, rotors and hubs fixed
    def joints(b1, b2):
        _, _, _, p1, p2 = F.five_bar(P, b1, b2)
        return np.array([0, b1, 0, p1 - b1, b2, 0, p2 - b2])
    Jac = np.column_stack([(joints(lt + h, -lt) - joints(lt - h, -lt)) / (2 * h),
                           (joints(lt, -lt + h) - joints(lt, -lt - h)) / (2 * h)])
    Mb = Jac.T @ Mq @ Jac - P.rotor_inertia * np.eye(2)     # without the rotors
    assert 2 * (Mb[0, 0] + Mb[0, 1]) == pytest.approx(JL, rel=1e-5)
    assert 2 * (Mb[0, 0] - Mb[0, 1]) == pytest.approx(JD, rel=1e-5)


def test_laguerre_30_realization_and_stability_helpers():
    S = structures.laguerre(30, 0.8, Ts=1e-3)            # T §2.5's basis (needs the factored evaluation)
    rho = np.random.default_rng(0).standard_normal(30)
    w = np.array([1e-3, 0.05, 0.3, 2.0])
    K = S.realization(rho)
    assert np.allclose(F.frequency_response(K, w), rho @ S.freqresp(w), rtol=1e-9, atol=1e-9)
    x = np.random.default_rng(1).standard_normal(300)
    y = np.array([plants.linear.step_filter(K).step(v) for v in [0.0]])   # constructs
    assert y.shape == (1,)
    assert np.allclose(np.asarray(rho @ S.filter(x)), _simulate_ss(K, x), atol=1e-9)
    assert F.stabilises_linearization(F.initial_controller())
    assert not F.stabilises_linearization(-1 * F.initial_controller())


def _simulate_ss(K, x):
    c = plants.linear.step_filter(K)
    return np.array([c.step(v) for v in x])


def test_robot_check_verdicts():
    good = F.robot_check(F.initial_controller(), seconds=3.0, memory=False)
    assert good.stable
    bad = F.robot_check(-1 * F.initial_controller(), seconds=3.0, memory=False)
    assert not bad.stable


def test_tracking_run_starts_at_rest():
    t, ref, y = F.tracking_run(F.initial_controller(), seconds=0.2, memory=False)
    assert t.size == 200 and ref[0] == 0 and y[0] == 0.0
    assert np.max(np.abs(y - ref)) < 0.05


def test_bad_input():
    with pytest.raises(InputError):
        F.FammddParameters(rotor_inertia=-1.0)
    with pytest.raises(InputError):
        F.FammddRobot(ltilde=2.0)
    with pytest.raises(InputError):
        F.FammddRobot().step(float("nan"))
    with pytest.raises(InputError):
        F.FammddParameters().state_space(channel="beta")
    with pytest.raises(ddmrc.DDMRCError):
        F.tuning_experiment(ddmrc.qtf([1.0], [1.0], 0.01), periods=2, nbits=5, memory=False)


def test_render_and_diagrams():
    robot = F.FammddRobot()
    img = robot.render(96, 72)
    assert img.shape == (72, 96, 3) and img.dtype == np.uint8 and img.std() > 5
    top = robot.render(64, 64, top=True)
    assert top.shape == (64, 64, 3)
    labels = {t.get_text() for t in FD.tuning_setup().axes[0].texts}
    assert {r"$K_\alpha$", r"$K_{\tilde\ell}$", "$r$", r"$\alpha_d$"} <= labels
    labels = {t.get_text() for t in FD.change_of_variables().axes[0].texts}
    assert {"$u_{m1}$", "$u_{m2}$", r"$\alpha_1$", r"$\alpha_2$"} <= labels
    fig = FD.schematic()
    assert fig.axes
