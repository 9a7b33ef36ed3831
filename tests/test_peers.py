"""The published expectations of two VRFT libraries, reproduced through ddmrc's public API (issue 15).

Each case is rebuilt here from the peer's public definition (plant, reference model, basis, prefilter, signals),
with the peer's own coefficient lists in powers of ``z`` (``control.tf(num, den, dt)`` takes them as they are),
and run through :func:`ddmrc.vrft` with the convention arguments only:

* ``L_convention="campi"``: the peers' prefilter ``L`` filters the virtual-reference error
  ``u - K(M^-1 - 1) y`` (ddmrc's ``L`` filters ``M u - K(1 - M) y``);
* ``edges``: the peers build the virtual reference ``r(t) = M^-1 y(t)`` for ``t = 0..N-1-d`` only (``d`` the
  relative degree of ``M``); ``"virtual-reference"`` is pyvrft's handling (the prefilter filters the virtual error),
  ``"prefiltered-virtual-reference"`` PythonVRFT's (the prefilter filters the data first);
* the basis as the peer's list of transfer functions, in its order (:func:`ddmrc.structures.from_basis`);
* PythonVRFT's ``loss`` is a mean: ``result.info["loss"]`` (``result.criterion`` is the sum).

The peers:

* PythonVRFT, A. Russo, github.com/rssalessio/PythonVRFT (commit 00a3f01, version 0.0.6): ``test/test_vrft.py``
  (``test_vrft``: ``theta = [1.93220784, -1.05808206, 1.26623764, 0.0088772]`` to 1e-5 in the infinity norm,
  ``loss = 0.00064687904235295`` to 1e-5, for 1000 and 1001 samples) and ``examples/notebook_example_1.ipynb``
  (noise-free PI: ``Theta: [-1.08  1.2 ]``, ``Loss: 4.49e-30``).  PythonVRFT is not installed here: it is the
  module ``vrft``, like pyvrft, and its ``ExtendedTF`` subclasses ``scipy.signal.ltisys.TransferFunctionDiscrete``,
  which recent scipy no longer exposes there.  Its numbers are therefore the published ones.  Run from a scratch
  checkout (with that import repaired) on the seeded data of :func:`test_pythonvrft_noisy_examples_against_pyvrft`,
  PythonVRFT agreed with ``edges="prefiltered-virtual-reference"`` to 1e-13 in parameters and loss, with and without
  instruments.
* pyvrft, D. Eckhard and E. Boeira, github.com/datadrivencontrol/pyvrft (``pyvrft`` 1.2, a test dependency):
  ``tests/test_vrft.py`` (a diagonal 2x2 plant, ``p = [0.2, -0.18, 0.2, -0.18]`` to float32's eps in the 2-norm),
  run here channel by channel, and pyvrft itself on the same data in every case.

What cannot be reproduced exactly: the peers' examples with noise (PythonVRFT's examples 2-4 and ``test_iv``,
pyvrft's ``example/siso.py`` and ``mimo.py``) draw it from ``np.random`` without a seed, so their printed numbers
are not reproducible by anyone; ``test_iv`` asserts no number.  Their definitions are run here with seeded noise,
ddmrc against pyvrft on the same data.

One difference of PythonVRFT that no convention reproduces: its virtual reference (``vrft_algo.virtual_reference``)
is zero after the first samples when the numerator of ``M`` in ``z`` has degree >= 1 (its examples and tests use
constant numerators), and its initial conditions ``y0`` enter only that computation; with a constant numerator
they are never used, so its results do not depend on ``y0`` (checked in the scratch run: ``y0 = [5]`` and ``[0]``
give the same ``theta`` in ``test_vrft``).
"""

import warnings

import control
import numpy as np
import pytest
from scipy import signal

import ddmrc
from ddmrc import Experiment, structures

pyvrft = pytest.importorskip("vrft", reason="pyvrft is a test dependency (environment.txt)")

PEER = {"L_convention": "campi"}


def _dlsim(num, den, dt, u):
    """The peers' simulation: scipy.signal.dlsim of num/den (in z) from rest."""
    t = np.arange(u.size) * dt
    _, y = signal.dlsim(signal.dlti(num, den, dt=dt), u, t)
    return y[:, 0]


def _pyvrft(u, y, y_iv, M, basis, L, dt):
    """pyvrft's vrft.design on one SISO channel; M, basis, L as (num, den) in z."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")               # scipy's BadCoefficients on leading zeros
        p = pyvrft.design(u.reshape(-1, 1), y.reshape(-1, 1), y_iv.reshape(-1, 1), signal.dlti(*M, dt=dt),
                          [[signal.dlti(*b, dt=dt)] for b in basis], signal.dlti(*L, dt=dt))
    return np.asarray(p, dtype=float).ravel()


def _tf(zpair, dt):
    return control.tf(*zpair, dt)


def _zmul(a, b):
    return np.polymul(a[0], b[0]), np.polymul(a[1], b[1])


def _campi_L(M):
    """The peers' L = M (1 - M), as (num, den) in z."""
    return _zmul(M, (np.polysub(M[1], M[0]), M[1]))


# ----------------------------------------------------------------------------------------------------------------
# PythonVRFT, test/test_vrft.py::test_vrft

PY_THETA = np.array([1.93220784, -1.05808206, 1.26623764, 0.0088772])
PY_LOSS = 0.00064687904235295
PY_M = ([0.2], [1, -0.8])
PY_BASIS = [([1], [1, 0]), ([1], [1, 0, 0]), ([1], [1, 0, 0, 0]), ([1, 0], [1, 1])]     # z/(z + 1): a pole at -1


@pytest.mark.parametrize("t_end", [10, 10 + 1e-2], ids=["N=1000", "N=1001"])
def test_pythonvrft_test_vrft(t_end):
    """A step from rest into 0.1/(z - 0.9), M = 0.2/(z - 0.8), prefilter M(1 - M), the basis [z^-1, z^-2, z^-3,
    z/(z + 1)]: PythonVRFT's expected theta and (mean) loss, at its tolerance 1e-5 for both lengths and at the
    printed digits for N = 1000 (the expectation was computed there: 1001 samples move theta by 5e-6)."""
    dt = 1e-2
    t = np.arange(0, t_end, dt)
    u = np.ones(t.size)
    y = _dlsim([0.1], [1, -0.9], dt, u)
    M = _tf(PY_M, dt)
    K = structures.from_basis([_tf(b, dt) for b in PY_BASIS])
    exp = Experiment(u, y, Ts=dt)
    res = ddmrc.vrft(exp, M, K, L=_tf(_campi_L(PY_M), dt), edges="prefiltered-virtual-reference", **PEER)
    assert np.abs(res.rho - PY_THETA).max() < 1e-5 and abs(res.info["loss"] - PY_LOSS) < 1e-5     # the peer's test
    assert res.info["n_samples"] == t.size - 1
    if t.size == 1000:
        np.testing.assert_allclose(res.rho, PY_THETA, rtol=0, atol=5e-9)      # theta printed to 8 decimals
        np.testing.assert_allclose(res.info["loss"], PY_LOSS, rtol=1e-10)     # loss printed to 14 digits
    # pyvrft on the same data (its edge handling; here y(0) = 0, so the same parameters)
    p = _pyvrft(u, y, y, PY_M, PY_BASIS, _campi_L(PY_M), dt)
    np.testing.assert_allclose(p, res.rho, rtol=1e-9, atol=1e-11)
    pv = ddmrc.vrft(exp, M, K, L=_tf(_campi_L(PY_M), dt), edges="virtual-reference", **PEER)
    np.testing.assert_allclose(pv.rho, p, rtol=1e-9, atol=1e-11)


# ----------------------------------------------------------------------------------------------------------------
# PythonVRFT, examples/notebook_example_1.ipynb (noise-free PI)

def _pythonvrft_example1():
    dt = 1e-2
    t = np.arange(0, 10, dt)
    u = np.ones(t.size)
    u[200:400] = 0.0
    u[600:800] = 0.0
    return dt, u, _dlsim([0.5], [1, -0.9], dt, u)


def test_pythonvrft_noise_free_pi_example():
    """Square wave into 0.5/(z - 0.9), M = 0.6/(z - 0.4), the PI basis [1/(z - 1), z/(z - 1)] in PythonVRFT's
    order: theta = [-1.08, 1.2] (the ideal controller 1.2 (z - 0.9)/(z - 1)), loss 4.5e-30 (zero)."""
    dt, u, y = _pythonvrft_example1()
    M = ([0.6], [1, -0.4])
    basis = [([1], [1, -1]), ([1, 0], [1, -1])]
    exp = Experiment(u, y, Ts=dt)
    res = ddmrc.vrft(exp, _tf(M, dt), structures.from_basis([_tf(b, dt) for b in basis]), L=_tf(_campi_L(M), dt),
                     edges="prefiltered-virtual-reference", **PEER)
    np.testing.assert_allclose(res.rho, [-1.08, 1.2], rtol=0, atol=1e-12)
    assert res.info["loss"] < 1e-25
    # ddmrc's own conventions give the same controller, integral(1) listing the basis the other way round
    own = ddmrc.vrft(exp, _tf(M, dt), structures.integral(1, Ts=dt))
    np.testing.assert_allclose(own.rho, [1.2, -1.08], rtol=0, atol=1e-12)
    p = _pyvrft(u, y, y, M, basis, _campi_L(M), dt)
    np.testing.assert_allclose(p, [-1.08, 1.2], rtol=0, atol=1e-12)


# ----------------------------------------------------------------------------------------------------------------
# pyvrft, tests/test_vrft.py::test_tf2ss, channel by channel

def _pyvrft_test_signals():
    N = 350
    t = np.linspace(0, N - 1, N)
    u1 = 0.5 - 0.5 * signal.square(2 * np.pi * t / N)
    u2 = 0.5 - 0.5 * signal.square(2 * np.pi * t / N - 3 * np.pi / 2)
    return u1, u2


def test_pyvrft_test_case_channel_by_channel():
    """G = diag(1/(z - 0.9)), Td = L = diag(0.2/(z - 0.8)), the PI basis [z/(z - 1), 1/(z - 1)] on each diagonal
    channel, two square waves: p = [0.2, -0.18, 0.2, -0.18] to float32's eps (the peer's test).  The plant is
    diagonal, so each channel is a SISO VRFT problem of its own."""
    G, Td = ([1], [1, -0.9]), ([0.2], [1, -0.8])
    basis = [([1, 0], [1, -1]), ([1], [1, -1])]
    K = structures.from_basis([_tf(b, 1) for b in basis])
    ours, theirs = [], []
    for u in _pyvrft_test_signals():
        y = _dlsim(*G, 1, u)
        exp = Experiment(u, y)
        res = ddmrc.vrft(exp, _tf(Td, 1), K, L=_tf(Td, 1), edges="virtual-reference", **PEER)
        ours.append(res.rho)
        theirs.append(_pyvrft(u, y, y, Td, basis, Td, 1))
        # the default conventions, and integral(1), which lists the PI basis in pyvrft's order
        np.testing.assert_allclose(ddmrc.vrft(exp, _tf(Td, 1), structures.integral(1)).rho, [0.2, -0.18], atol=1e-12)
    p0 = np.array([0.2, -0.18, 0.2, -0.18])
    assert np.linalg.norm(np.concatenate(ours) - p0) < np.finfo(np.float32).eps
    for rho in ours:
        np.testing.assert_allclose(rho, [0.2, -0.18], rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.concatenate(ours), np.concatenate(theirs), rtol=0, atol=1e-12)
    # the peer's MIMO call itself, on the same data
    u = np.column_stack(_pyvrft_test_signals())
    g, td = signal.TransferFunction(*G, dt=1), signal.TransferFunction(*Td, dt=1)
    cpi = [[signal.TransferFunction(*b, dt=1)] for b in basis]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        y = pyvrft.filter([[g, 0], [0, g]], u)
        p = pyvrft.design(u, y, y, [[td, 0], [0, td]], [[cpi, []], [[], cpi]], [[td, 0], [0, td]])
    np.testing.assert_allclose(np.ravel(p), np.concatenate(ours), rtol=0, atol=1e-12)


# ----------------------------------------------------------------------------------------------------------------
# the peers' noisy examples, with seeded noise: ddmrc against pyvrft on the same data

def test_pyvrft_siso_example_with_noise():
    """pyvrft's example/siso.py (G = 1/(z - 0.9), a step at t = 1, N = 100, white noise of variance 0.1, Td =
    0.2/(z - 0.8), L = 0.25/(z - 0.75), PI basis), noise seeded here, and an IV variant with a second record.  The
    noise makes y(0) nonzero, so the edge handling matters: pyvrft's is edges='virtual-reference'."""
    rng = np.random.default_rng(2019)
    N = 100
    u = np.ones(N)
    u[0] = 0.0
    y0 = _dlsim([1], [1, -0.9], 1, u)
    y, y2 = (y0 + np.sqrt(0.1) * rng.standard_normal(N) for _ in range(2))
    Td, L = ([0.2], [1, -0.8]), ([0.25], [1, -0.75])
    basis = [([1, 0], [1, -1]), ([1], [1, -1])]
    K = structures.from_basis([_tf(b, 1) for b in basis])
    for yiv in (y, y2):
        p = _pyvrft(u, y, yiv, Td, basis, L, 1)
        e2 = None if yiv is y else Experiment(u, yiv)
        res = ddmrc.vrft(Experiment(u, y), _tf(Td, 1), K, L=_tf(L, 1), instrument_experiment=e2,
                         edges="virtual-reference", **PEER)
        np.testing.assert_allclose(res.rho, p, rtol=1e-9, atol=1e-11)
        rest = ddmrc.vrft(Experiment(u, y), _tf(Td, 1), K, L=_tf(L, 1), instrument_experiment=e2, **PEER)
        assert np.abs(rest.rho - p).max() > 1e-6          # ddmrc's own edges differ on these data


@pytest.mark.parametrize("example", ["example3", "example4"])
def test_pythonvrft_noisy_examples_against_pyvrft(example):
    """PythonVRFT's examples 3 (0.5/(z - 0.9), M = 0.6/(z - 0.4), PI basis) and 4 (Campi et al.'s three-pulley
    plant, M = (1 - a)^2 z^-3 / (1 - a z^-1)^2, six-parameter integral basis), seeded white input and output
    noise of std 0.5, least squares and IV with a second record.  pyvrft on the same data is matched with
    edges='virtual-reference'; PythonVRFT itself (not installable here, see the module docstring) matched
    edges='prefiltered-virtual-reference' in a scratch run."""
    rng = np.random.default_rng(3 if example == "example3" else 4)
    if example == "example3":
        dt, N, G = 1e-2, 1000, ([0.5], [1, -0.9])
        M = ([0.6], [1, -0.4])
        basis = [([1], [1, -1]), ([1, 0], [1, -1])]
    else:
        dt, N = 0.05, 200
        G = ([0.28261, 0.50666], [1, -1.41833, 1.58939, -1.31608, 0.88642])
        a = np.exp(-dt * 10)
        M = ([(1 - a) ** 2], [1, -2 * a, a ** 2, 0])
        basis = [([1, 0], [1, -1]), ([1], [1, -1]), ([1], [1, -1, 0]), ([1], [1, -1, 0, 0]), ([1], [1, -1, 0, 0, 0]),
                 ([1], [1, -1, 0, 0, 0, 0])]
    u = rng.standard_normal(N)
    y1, y2 = (_dlsim(*G, dt, u) + 0.5 * rng.standard_normal(N) for _ in range(2))
    K = structures.from_basis([_tf(b, dt) for b in basis])
    if example == "example4":                              # the example's basis is integral(5), in its order
        np.testing.assert_allclose(K.nums, structures.integral(5).nums, atol=1e-12)
    L = _campi_L(M)
    for yiv in (y1, y2):
        p = _pyvrft(u, y1, yiv, M, basis, L, dt)
        e2 = None if yiv is y1 else Experiment(u, yiv, Ts=dt)
        res = ddmrc.vrft(Experiment(u, y1, Ts=dt), _tf(M, dt), K, L=_tf(L, dt), instrument_experiment=e2,
                         edges="virtual-reference", **PEER)
        np.testing.assert_allclose(res.rho, p, rtol=1e-8, atol=1e-10)
