"""The FAMMDD notebooks' design helpers (reconstruct, loop_shaping, sensitivity_peak): no pybullet needed."""

import numpy as np
import pytest

import ddmrc
from ddmrc import evaluation, plants, signals, systems
from ddmrc.exceptions import InputError
from ddmrc.plants import fammdd as F

PRINTED_M1 = ([1, -3.75, 5.32, -3.42, 0.898, -0.037], [0, 0, 0, 0, 0.00137, -0.00135],
              [0.005, 0.005, 0.005, 0.0005, 0.0005])


def test_reconstruct_gives_unit_static_gain_and_a_double_zero_of_one_minus_m():
    A, B, dev = F.reconstruct(*PRINTED_M1)
    assert A[0] == 1 and np.all(B[:4] == 0)
    assert np.abs(dev).max() < 3                               # a few half-units of the printed digits
    assert B.sum() / A.sum() == pytest.approx(1.0, abs=1e-9)   # M(1) = 1 (both sums are about 1e-5)
    n = A - B                                                  # 1 - M = (A - B) / A, in powers of q^-1
    assert systems.unit_root_multiplicity(n) >= 2
    assert np.sum(n) == pytest.approx(0, abs=1e-12) and np.sum(np.arange(6) * n) == pytest.approx(0, abs=1e-12)
    with pytest.raises(InputError, match="6 coefficients"):
        F.reconstruct([1, 2], [0, 1], [0.1])


def test_loop_shaping_on_the_linearised_frf():
    P = F.FammddParameters()
    Ts = P.Ts
    w = 2 * np.pi * np.arange(1, 2048) / 4095 / Ts
    G = systems.freqresp(F.linearized(P), w * Ts)
    K, info = F.loop_shaping(w, G, 60.0, Ts)
    b, a = systems.qcoeffs(K)
    assert a.size - 1 == 5
    assert 140 < info["wn"] < 170 and info["pm"] >= 30                     # the notch at the first resonance
    L = systems.freqresp(K, w * Ts) * G
    assert np.max(np.abs(1 / (1 + L))) == pytest.approx(info["max_S"], rel=1e-9)
    i = np.argmin(np.abs(w - 60.0))
    assert abs(L[i]) == pytest.approx(1.0, rel=1e-9)                      # |K G|(wc) = 1
    assert set(info) >= {"beta", "zp", "zz", "ratio", "wc"}
    with pytest.raises(InputError, match="100 and 300"):
        F.loop_shaping(w[w < 90], G[w < 90], 60.0, Ts)


def test_sensitivity_peak_is_the_peak_of_one_minus_measured_T():
    G = ddmrc.qtf([0, 0.2, 0.1], [1, -1.2, 0.5], 1.0)
    K = ddmrc.qtf([0.5], [1], 1.0)
    r = signals.prbs(7, 3)
    exp = plants.closed_loop_experiment(plants.LinearPlant(G), K, r, period=127)
    peak, wpk = F.sensitivity_peak(exp)
    w, T = evaluation.measured_T(exp)
    assert peak == np.max(np.abs(1 - T)) and wpk in w
    S = systems.freqresp(ddmrc.qtf([1, -1.2, 0.5], np.polyadd([1, -1.2, 0.5], [0, 0.1, 0.05])[-3:], 1.0), w)
    assert peak == pytest.approx(np.max(np.abs(S)), rel=1e-6)
