"""ddmrc.validate between the DFT lines: check="all" (the default) against T's check="lines" (issue 15).

The soundness property: on noise-free periodic data, a controller is validated only if it stabilises the
plant, whatever the filter X (T Theorem 4.1 holds for every stable X; the test must not be decided by
where the DFT grid falls).
"""

import warnings

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

import ddmrc
from ddmrc import plants, signals, structures
from ddmrc.exceptions import InputError
from ddmrc.systems import is_stabilizing
from ddmrc.validation import GridWarning, validate

TS = 0.1


@pytest.fixture(scope="module")
def first_order():
    """The issue's reproducer: G = 0.1 q^-1 / (1 - 0.9 q^-1), PRBS Np = 127 (63 lines), 4 periods."""
    G = ddmrc.qtf([0, 0.1], [1, -0.9], TS)
    r = signals.prbs(7, 4)
    free = plants.open_loop_experiment(plants.LinearPlant(G), r, period=127)
    noisy = plants.open_loop_experiment(plants.LinearPlant(G, noise_std=0.01), r, period=127, seed=1)
    return G, free, noisy


def test_flexible_X_does_not_validate_a_destabilising_controller(first_order):
    G, free, noisy = first_order
    K = ddmrc.qtf([-5.0], [1.0], TS)                        # positive feedback: destabilises G
    assert not is_stabilizing(G, K)
    for exp in (free, noisy):
        for n in (8, 90, 200):
            v = validate(K, exp, structures.fir(n, Ts=TS), delta_N=0.9)
            assert not v.validated and v.gamma >= 1 - 1e-6, (n, v.gamma)
    # T's test at the lines alone: an X with as many free parameters as the lines have real conditions is refused
    with pytest.raises(InputError, match="check='all'"):
        validate(K, noisy, structures.fir(200, Ts=TS), delta_N=0.9, check="lines")
    # ... and a validation that the response between the lines contradicts is reported
    with pytest.warns(GridWarning, match="between them"):
        v = validate(K, noisy, structures.fir(90, Ts=TS), delta_N=0.9, check="lines")
    assert v.validated and v.info["between_max"] > 1


def test_all_reports_where_it_was_decided(first_order):
    G, free, _ = first_order
    K = ddmrc.qtf([2.0], [1.0], TS)
    assert is_stabilizing(G, K)
    lines = validate(K, free, structures.fir(7, Ts=TS), delta_N=0.9, check="lines")
    every = validate(K, free, structures.fir(7, Ts=TS), delta_N=0.9)
    assert every.validated and every.info["check"] == "all" and lines.info["check"] == "lines"
    assert every.gamma >= lines.gamma - 1e-9                # more frequencies: never a smaller bound
    assert np.isclose(every.gamma, np.abs(every.Delta_hat).max())
    assert every.w_peak in every.frequencies and np.all(np.diff(every.frequencies) > 0)
    assert every.info["decided_by"].size >= 1 and isinstance(every.info["between_lines"], bool)
    assert every.info["rounds"] >= 1 and every.info["dense_points"] >= 16 * 63


def test_all_needs_every_line_excited(first_order):
    G = first_order[0]
    Np = 64
    k = np.arange(Np)
    r = np.zeros(Np)
    for line in range(1, Np // 2, 2):                       # a multisine on the odd lines only
        r += np.cos(2 * np.pi * line * k / Np + line)
    exp = plants.open_loop_experiment(plants.LinearPlant(G), np.tile(r, 3), period=Np)
    with pytest.raises(InputError, match="every line"):
        validate(ddmrc.qtf([2.0], [1.0], TS), exp, structures.fir(3, Ts=TS), delta_N=0.9)
    v = validate(ddmrc.qtf([2.0], [1.0], TS), exp, structures.fir(3, Ts=TS), delta_N=0.9, check="lines")
    assert v.validated


def test_period_shorter_than_the_plant_response_warns():
    G = ddmrc.qtf([0, 0.02], [1, -0.98], TS)               # settles in hundreds of samples
    exp = plants.open_loop_experiment(plants.LinearPlant(G), signals.prbs(6, 3), period=63)
    with pytest.warns(GridWarning, match="longer period"):
        validate(ddmrc.qtf([1.0], [1.0], TS), exp, structures.fir(3, Ts=TS), delta_N=0.9)


def test_nonperiodic_checks_between_the_grid_frequencies(first_order):
    G = first_order[0]
    exp = plants.open_loop_experiment(plants.LinearPlant(G), signals.prbs(10, 1)[:1000], snr=10, seed=3)
    K = ddmrc.qtf([2.0], [1.0], TS)
    lines = validate(K, exp, structures.fir(3, Ts=TS), delta_N=0.9, l2=50, check="lines")
    every = validate(K, exp, structures.fir(3, Ts=TS), delta_N=0.9, l2=50)
    assert every.info["check"] == "all" and every.gamma >= lines.gamma - 1e-9
    assert every.validated == (every.gamma <= 0.9)


def test_bad_check_argument(first_order):
    with pytest.raises(InputError, match="`check`"):
        validate(ddmrc.qtf([2.0], [1.0], TS), first_order[1], delta_N=0.9, check="everywhere")


# --------------------------------------------------------------------------------------------------
# the property: validated => stabilising, on noise-free periodic data, for every X
# --------------------------------------------------------------------------------------------------
POLE = st.floats(-0.7, 0.7, allow_nan=False)
ZERO = st.floats(-0.9, 0.9, allow_nan=False)


@given(poles=st.lists(POLE, min_size=1, max_size=3), zero=ZERO, gain=st.floats(0.05, 2.0),
       k=st.floats(-6.0, 6.0), ki=st.one_of(st.just(0.0), st.floats(0.01, 0.5)), n=st.integers(0, 70))
@example(poles=[0.5], zero=0.0, gain=1.0, k=-1.5, ki=0.0, n=70)           # flexible X, destabilising K
@example(poles=[0.6, -0.3], zero=0.5, gain=0.5, k=1.0, ki=0.1, n=40)      # an integrating K
def test_validated_only_if_stabilising(poles, zero, gain, k, ki, n):
    den = np.poly(poles)                                   # in q^-1: 1 - sum(p) q^-1 + ...
    num = gain * np.array([0.0, 1.0, -zero])               # one delay, a zero inside the unit circle
    G = ddmrc.qtf(num, den, 1.0)
    K = ddmrc.qtf([k + ki, -k], [1.0, -1.0], 1.0) if ki else ddmrc.qtf([k], [1.0], 1.0)
    exp = plants.open_loop_experiment(plants.LinearPlant(G), signals.prbs(6, 2), period=63)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GridWarning)
        v = validate(K, exp, structures.fir(n), delta_N=0.9)
    if v.validated:
        assert is_stabilizing(G, K), (poles, zero, gain, k, ki, n, v.gamma, v.w_peak)


def test_the_property_is_not_vacuous():
    """Both verdicts occur among the property's cases: validated stabilising ones and rejected destabilising ones."""
    G = ddmrc.qtf([0.0, 0.5, -0.25], np.poly([0.6, -0.3]), 1.0)
    exp = plants.open_loop_experiment(plants.LinearPlant(G), signals.prbs(6, 2), period=63)
    verdicts = {k: validate(ddmrc.qtf([k], [1.0], 1.0), exp, structures.fir(40), delta_N=0.9).validated
                for k in (0.5, 1.0, 3.0, 6.0, -2.0)}
    truth = {k: is_stabilizing(G, ddmrc.qtf([k], [1.0], 1.0)) for k in verdicts}
    assert any(verdicts.values()) and not all(truth.values())
    assert all(truth[k] for k, v in verdicts.items() if v)
