"""Tests of ddmrc.iterative.plants: the plants of the IFT thesis (B) shared by the book's IFT notebooks."""

import control
import numpy as np
import pytest

from ddmrc import iterative as I
from ddmrc import plants, structures, systems
from ddmrc.systems import qcoeffs, qtf


def test_bindi3_is_the_system_of_B_section_3():
    p = I.Bindi3()
    assert p.Ts == 1.0 and p.reset(seed=5) == 0.0
    u = np.random.default_rng(0).normal(size=30)
    x = z = 0.0
    for uk in u:                                  # B §3: x+ = x - 0.1 x^3 - 0.1 u, z+ = z - 0.2 x^3 - 0.2 z^3
        x, z = x - 0.1 * x**3 - 0.1 * uk, z - 0.2 * x**3 - 0.2 * z**3
        assert p.step(uk) == z
    assert p.reset() == 0.0 and p.x == p.z == 0.0
    # a plant of the protocol: one experiment gives B's J_0 with B's square wave and reference model
    r = np.where(np.arange(250) < 125, 1.0, -1.0)
    J0 = I.criterion(I.Bindi3(), structures.integral(3), [0.02, 0, 0, 0], r=r, M=qtf([0, 0.05], [1, -0.95], 1),
                     scale="sum", noise=True)
    assert J0 == pytest.approx(56.0030, abs=5e-5)


def test_zoh_and_robot_joint():
    s = control.tf("s")
    G = I.zoh(1 / (s * (s + 1)), 0.1)
    ref = control.sample_system(1 / (s * (s + 1)), 0.1, "zoh")
    w = np.linspace(0.01, 3, 50)
    assert G.dt == 0.1 and np.allclose(systems.freqresp(G, w), systems.freqresp(ref, w), rtol=1e-10)
    G, M = I.robot_joint(0.01)
    Gref = (1 / s) * (7 / (s + 1)) * (s**2 + 12 * s + 225) / (s**2 + 15.3 * s + 289)
    assert G.dt == M.dt == 0.01
    for a, b in ((G, Gref), (M, 2.2 / (s**2 + 3 * s + 2.2))):
        assert np.allclose(systems.freqresp(a, w * 0.01), systems.freqresp(control.sample_system(b, 0.01, "zoh"),
                                                                          w * 0.01), rtol=1e-9)
    assert systems.is_stable(M) and np.isclose(control.dcgain(M), 1.0)
    bg, ag = qcoeffs(G)
    assert systems.unit_root_multiplicity(ag) == 1        # the joint integrates


def test_pid_parameterisation_round_trip():
    tau, Ts = 0.01, 0.01
    rho = I.pid_parameters(0.0825, 8.008, 0.5005, tau)
    assert np.allclose(I.pid_gains(rho, tau), (0.0825, 8.008, 0.5005), rtol=1e-12)
    C = I.tustin_pid(tau, Ts)
    assert C.n_params == 3
    # the Tustin image of (rho1 s^2 + rho2 s + rho3)/(tau s^2 + s) at a frequency well below Nyquist
    w = 0.5
    sj = 1j * w                                                    # rad/s; w Ts rad/sample
    ct = (rho[0] * sj**2 + rho[1] * sj + rho[2]) / (tau * sj**2 + sj)
    assert C.freqresp(rho, np.array([w * Ts]))[0] == pytest.approx(ct, rel=1e-4)
    G, M = I.robot_joint(Ts)
    assert systems.is_stabilizing(G, C.controller(rho))           # B §5.5: the AMIGO start stabilises
    y, _ = I.response(plants.LinearPlant(G), C, rho, np.ones(1500))
    assert 0.8 < y[-1] < 1.2                                       # settling towards the step (slowly: B J_0)
