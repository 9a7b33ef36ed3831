"""Tests of ddmrc.signals: excitation signals, periodic helpers, correlations and spectra."""

import numpy as np
import pytest
from helpers import stable_plants, tf_response
from hypothesis import given
from hypothesis import strategies as st

import ddmrc
from ddmrc import signals, systems
from ddmrc.exceptions import InputError

# --- PRBS -------------------------------------------------------------------------------------

@pytest.mark.parametrize("nbits", [2, 3, 5, 6, 8, 10])
def test_prbs_period_values_and_sum(nbits):
    Np = 2 ** nbits - 1
    r = signals.prbs(nbits, periods=3, amplitude=2.5)
    assert r.size == 3 * Np
    assert set(np.unique(r)) == {-2.5, 2.5}
    np.testing.assert_array_equal(r[:Np], r[Np:2 * Np])
    np.testing.assert_array_equal(r[:Np], r[2 * Np:])
    assert np.isclose(r[:Np].sum(), 2.5)                  # one more +a than -a in each period
    # and the sequence has no shorter period
    for p in range(1, Np):
        if Np % p == 0:
            assert not np.array_equal(r[:Np], np.roll(r[:Np], p))


@pytest.mark.parametrize("nbits", [3, 6, 8])
def test_prbs_autocorrelation_and_spectrum(nbits):
    Np = 2 ** nbits - 1
    r = signals.prbs(nbits)
    R = signals.periodic_xcorr(r, r)
    assert np.isclose(R[0], 1.0)
    np.testing.assert_allclose(R[1:], -1.0 / Np, atol=1e-12)
    Phi = signals.periodic_spectrum(r)
    assert np.isclose(Phi[0], 1.0 / Np)
    np.testing.assert_allclose(Phi[1:], (Np + 1) / Np, rtol=1e-12)
    # (2.16): the spectrum is the DFT of the periodic auto-correlation
    np.testing.assert_allclose(np.fft.fft(R).real, Phi, atol=1e-12)


@pytest.mark.parametrize("kw, match", [
    (dict(nbits=1), "`nbits`"), (dict(nbits=6.5), "`nbits`"), (dict(nbits=40), "`nbits`"),
    (dict(nbits=6, periods=0), "`periods`"), (dict(nbits=6, periods=1.5), "`periods`"),
    (dict(nbits=6, amplitude=0), "`amplitude`"), (dict(nbits=6, amplitude=np.nan), "`amplitude`"),
])
def test_prbs_bad_input(kw, match):
    with pytest.raises(InputError, match=match):
        signals.prbs(**kw)


# --- multisine --------------------------------------------------------------------------------

def test_multisine_lines_and_amplitudes():
    Np = 64
    lines = [1, 3, 7, 20]
    amps = [1.0, 0.5, 2.0, 0.25]
    x = signals.multisine(Np, lines=lines, amplitudes=amps, periods=2)
    assert x.size == 2 * Np
    np.testing.assert_allclose(x[:Np], x[Np:])
    X = np.fft.fft(x[:Np])
    mag = np.abs(X[: Np // 2 + 1])
    np.testing.assert_allclose(mag[lines], np.array(amps) * Np / 2, rtol=1e-12)
    others = np.setdiff1d(np.arange(Np // 2 + 1), lines)
    assert np.all(mag[others] < 1e-9)


def test_multisine_default_lines_and_phases():
    Np = 31
    x = signals.multisine(Np)
    X = np.fft.fft(x)
    assert abs(X[0]) < 1e-9                                # no DC
    np.testing.assert_allclose(np.abs(X[1:]), Np / 2, rtol=1e-10)
    # Schroeder phases give a much lower crest factor than zero phases
    x0 = signals.multisine(Np, phases=np.zeros(15))
    assert np.abs(x).max() < 0.6 * np.abs(x0).max()
    # random phases are reproducible from the seed
    np.testing.assert_array_equal(signals.multisine(Np, phases="random", seed=3),
                                  signals.multisine(Np, phases="random", seed=3))
    assert not np.allclose(signals.multisine(Np, phases="random", seed=3),
                           signals.multisine(Np, phases="random", seed=4))


def test_multisine_bad_input():
    with pytest.raises(InputError, match="`period`"):
        signals.multisine(1)
    with pytest.raises(InputError, match="`period`"):
        signals.multisine(10.5)
    with pytest.raises(InputError, match="`lines`"):
        signals.multisine(10, lines=[6])
    with pytest.raises(InputError, match="`phases`"):
        signals.multisine(10, phases="zero")


# --- periodic helpers -------------------------------------------------------------------------

def test_periodic_and_period_average(rng):
    x1 = rng.standard_normal(7)
    x = signals.periodic(x1, 4)
    np.testing.assert_array_equal(x, np.tile(x1, 4))
    noise = rng.standard_normal(28)
    avg = signals.period_average(x + noise, 7)
    np.testing.assert_allclose(avg, x1 + noise.reshape(4, 7).mean(axis=0), atol=1e-14)


@pytest.mark.parametrize("x, period, match", [
    (np.ones(10), 3, "not a whole number of periods"),
    (np.ones(9), 1.5, "`period`"),
    (np.ones(9), 0, "`period`"),
    (np.r_[np.ones(8), np.nan], 3, "NaN or inf"),
    (np.ones((3, 3)), 3, "1-D"),
])
def test_period_average_bad_input(x, period, match):
    with pytest.raises(InputError, match=match):
        signals.period_average(x, period)


def _direct_periodic_xcorr(x, y):
    Np = x.size
    return np.array([sum(x[(t - tau) % Np] * y[t] for t in range(Np)) / Np for tau in range(Np)])


def test_periodic_xcorr_against_direct_loop(rng):
    x, y = rng.standard_normal(11), rng.standard_normal(11)
    np.testing.assert_allclose(signals.periodic_xcorr(x, y), _direct_periodic_xcorr(x, y), atol=1e-13)
    # the cross-spectrum is its DFT
    np.testing.assert_allclose(signals.periodic_cross_spectrum(x, y),
                               np.fft.fft(_direct_periodic_xcorr(x, y)), atol=1e-12)
    with pytest.raises(InputError, match="equal length"):
        signals.periodic_xcorr(x, y[:-1])


def test_periodic_xcorr_of_filtered_signal_is_filter_times_spectrum(rng):
    # Phi_xy = H Phi_x for y = H x in periodic steady state
    G = ddmrc.qtf([0, 0.5, 0.25], [1, -0.6], 1)
    x = rng.standard_normal(16)
    y = systems.lsim_periodic(G, x)
    w = 2 * np.pi * np.arange(16) / 16
    np.testing.assert_allclose(signals.periodic_cross_spectrum(x, y),
                               tf_response(G, w) * signals.periodic_spectrum(x), atol=1e-12)


# --- non-periodic correlations and spectra ----------------------------------------------------

@given(N=st.integers(5, 60), maxlag=st.integers(0, 4), seed=st.integers(0, 2**32 - 1))
def test_xcorr_against_numpy_correlate(N, maxlag, seed):
    g = np.random.default_rng(seed)
    x, y = g.standard_normal(N), g.standard_normal(N)
    lags, R = signals.xcorr(x, y, maxlag)
    np.testing.assert_array_equal(lags, np.arange(-maxlag, maxlag + 1))
    full = np.correlate(y, x, mode="full") / N            # index tau + N - 1: sum_t x(t - tau) y(t)
    np.testing.assert_allclose(R, full[lags + N - 1], atol=1e-12)
    # several signals at once
    Y = np.vstack([y, 2 * x])
    _, R2 = signals.xcorr(x, Y, maxlag)
    np.testing.assert_allclose(R2[0], R, atol=1e-12)
    np.testing.assert_allclose(R2[1], 2 * (np.correlate(x, x, "full") / N)[lags + N - 1], atol=1e-12)


def test_xcorr_bad_input(rng):
    x = rng.standard_normal(10)
    with pytest.raises(InputError, match="`y`"):
        signals.xcorr(x, x[:-1], 2)
    with pytest.raises(InputError, match="`maxlag`"):
        signals.xcorr(x, x, 10)
    with pytest.raises(InputError, match="`maxlag`"):
        signals.xcorr(x, x, 1.5)


def test_windowed_spectrum(rng):
    N, l2 = 200, 6
    x, y = rng.standard_normal(N), rng.standard_normal(N)
    w, Phi = signals.windowed_spectrum(x, y, l2)
    np.testing.assert_allclose(w, 2 * np.pi * np.arange(l2 + 1) / (2 * l2 + 1))
    full = np.correlate(y, x, mode="full") / N
    tau = np.arange(-l2, l2 + 1)
    ref = np.array([np.sum(full[tau + N - 1] * np.exp(-1j * tau * wk)) for wk in w])
    np.testing.assert_allclose(Phi, ref, atol=1e-12)
    # given frequencies, and the auto-spectrum is real
    w2, P2 = signals.windowed_spectrum(x, x, l2, w=[0.1, 1.0])
    np.testing.assert_allclose(w2, [0.1, 1.0])
    np.testing.assert_allclose(P2.imag, 0, atol=1e-12)


def test_windowed_spectrum_of_filtered_white_noise_is_close_to_filter(rng):
    # y = G x with x white: Phi_xy ~ G Phi_x = G (for unit variance and a short impulse response)
    G = ddmrc.qtf([0, 1.0, 0.5], [1], 1)
    x = rng.standard_normal(200_000)
    y = systems.lsim(G, x)
    w, Phi = signals.windowed_spectrum(x, y, 5)
    np.testing.assert_allclose(Phi, tf_response(G, w), atol=0.05)     # ~5 standard errors


@given(G=stable_plants(), nbits=st.integers(4, 7), periods=st.integers(1, 3))
def test_frf_periodic_recovers_plant(G, nbits, periods):
    Np = 2 ** nbits - 1
    r = signals.prbs(nbits, periods)
    y = np.tile(systems.lsim_periodic(G, r[:Np]), periods)
    w, H = signals.frf_periodic(r, y, Np)
    np.testing.assert_allclose(w, 2 * np.pi * np.arange(1, (Np - 1) // 2 + 1) / Np)
    np.testing.assert_allclose(H, tf_response(G, w), rtol=1e-9, atol=1e-11)
    w0, H0 = signals.frf_periodic(r, y, Np, lines=[0, 2])
    np.testing.assert_allclose(H0, tf_response(G, w0), rtol=1e-9, atol=1e-11)


def test_frf_periodic_skips_unexcited_lines():
    Np = 32
    u = signals.multisine(Np, lines=[2, 5], periods=2)
    G = ddmrc.qtf([0, 1], [1, -0.5], 1)
    y = np.tile(systems.lsim_periodic(G, u[:Np]), 2)
    w, H = signals.frf_periodic(u, y, Np)
    np.testing.assert_allclose(w, 2 * np.pi * np.array([2, 5]) / Np)
    np.testing.assert_allclose(H, tf_response(G, w), rtol=1e-10)


def test_snr_noise_std(rng):
    y0 = 3.0 * rng.standard_normal(1000)
    s = signals.snr_noise_std(y0, 10.0)
    assert np.isclose(np.var(y0) / s ** 2, 10.0)
    H = ddmrc.qtf([1.0], [1, -0.5], 1)                   # ||H||_2^2 = 4/3
    sH = signals.snr_noise_std(y0, 10.0, H)
    assert np.isclose(np.var(y0) / (sH ** 2 * 4 / 3), 10.0, rtol=1e-9)
    for bad in (0, -1, np.inf, np.nan):
        with pytest.raises(InputError, match="`snr`"):
            signals.snr_noise_std(y0, bad)


def test_signal_arguments_must_be_real_numbers():
    with pytest.raises(ddmrc.InputTypeError, match=r"`x` is a str"):
        signals.xcorr("abc", np.ones(3), 1)
    with pytest.raises(InputError, match=r"`x` is complex.*np\.real\(x\)"):
        signals.xcorr(np.ones(4) + 1j, np.ones(4), 1)
    ones = np.ones(4)
    np.testing.assert_array_equal(signals.xcorr(ones + 0j, ones, 1), signals.xcorr(ones, ones, 1))
    with pytest.raises(ddmrc.InputTypeError, match=r"`x` must be an array of numbers"):
        signals.xcorr([object()] * 4, np.ones(4), 1)
