"""Tests of ddmrc.data.Experiment: validation on construction and derived properties."""

import numpy as np
import pytest

from ddmrc import Experiment, InputError, InputTypeError, signals


@pytest.fixture
def r():
    return signals.prbs(5, periods=3)             # 93 samples, period 31


def test_open_loop_properties(r):
    y = np.roll(r, 1)
    e = Experiment(r, y, Ts=0.1, period=31)
    assert e.N == 93 and e.n_periods == 3 and e.periodic and not e.closed_loop
    assert e.u is e.r
    assert e.u1 is None and e.u2 is None
    assert e.Ts == 0.1 and isinstance(e.Ts, float)
    assert "open-loop" in repr(e) and "period=31 x 3" in repr(e)
    np.testing.assert_array_equal(e.averaged["r"], r[:31])
    assert set(e.averaged) == {"r", "y"}
    np.testing.assert_allclose(e.dft["R"], np.fft.fft(r[:31]))
    np.testing.assert_allclose(e.dft["Y"], np.fft.fft(y[:31]))


def test_non_periodic_properties(r):
    e = Experiment(list(r), list(r))                # lists are accepted
    assert not e.periodic and e.n_periods is None and e.period is None
    assert isinstance(e.r, np.ndarray)
    with pytest.raises(InputError, match="`period`"):
        e.averaged


def test_column_vectors_are_flattened(r):
    e = Experiment(r[:, None], r[None, :])
    assert e.r.shape == (93,) and e.y.shape == (93,)


def test_averaging_removes_noise_mean(rng, r):
    noise = rng.standard_normal(93)
    e = Experiment(r, r + noise, period=31)
    np.testing.assert_allclose(e.averaged["y"], r[:31] + noise.reshape(3, 31).mean(axis=0))


@pytest.mark.parametrize("which", ["u1", "u2", "both"])
def test_closed_loop_completion(rng, r, which):
    u1 = rng.standard_normal(r.size)
    kw = {"u1": u1} if which == "u1" else {"u2": u1 + r} if which == "u2" else {"u1": u1, "u2": u1 + r}
    e = Experiment(r, rng.standard_normal(r.size), period=31, **kw)
    assert e.closed_loop
    np.testing.assert_allclose(e.u1, u1, atol=1e-14)
    np.testing.assert_allclose(e.u2, u1 + r, atol=1e-14)
    assert e.u is e.u2
    assert set(e.averaged) == {"r", "y", "u1", "u2"}
    assert set(e.dft) == {"R", "Y", "U1", "U2"}
    assert "closed-loop" in repr(e)


def test_experiment_is_frozen(r):
    e = Experiment(r, r)
    with pytest.raises(AttributeError):
        e.r = r


@pytest.mark.parametrize("kwargs, match", [
    (dict(y=np.zeros(92)), r"`y` has 92 samples but `r` has 93"),
    (dict(u1=np.zeros(94)), r"`u1` has 94 samples"),
    (dict(u2=np.zeros(10)), r"`u2` has 10 samples"),
    (dict(y=np.r_[np.zeros(92), np.nan]), r"`y` contains NaN or inf.*92"),
    (dict(y=np.r_[np.inf, np.zeros(92)]), r"`y` contains NaN or inf"),
    (dict(u1=np.r_[np.zeros(92), -np.inf]), r"`u1` contains NaN or inf"),
    (dict(period=31.5), r"`period` must be an integer"),
    (dict(period="31"), r"`period` must be an integer"),
    (dict(period=True), r"`period` must be an integer"),
    (dict(period=2), r"`period` must be at least 3"),
    (dict(period=30), r"not a whole number of periods of 30.*keep 90 samples"),
    (dict(Ts=0.0), r"`Ts` must be a positive"),
    (dict(Ts=np.nan), r"`Ts` must be a positive"),
    (dict(y=np.zeros((93, 2))), r"`y` must be a 1-D signal"),
])
def test_bad_input(r, kwargs, match):
    kw = dict(y=np.zeros(93))
    kw.update(kwargs)
    y = kw.pop("y")
    with pytest.raises(InputError, match=match):
        Experiment(r, y, **kw)


def test_bad_excitation():
    with pytest.raises(InputError, match="`r` contains NaN"):
        Experiment(np.r_[1.0, np.nan, 0.0], np.zeros(3))
    with pytest.raises(InputError, match="`r` is constant: periodic data"):
        Experiment(np.ones(10), np.ones(10), period=5)
    with pytest.raises(InputError, match="`r` is identically zero"):
        Experiment(np.zeros(10), np.ones(10))
    with pytest.raises(InputError, match="`r` must have at least 2 samples"):
        Experiment([1.0], [0.0])


def test_step_from_rest_is_an_excitation():
    # T's estimators filter from rest (zero before t = 0): a constant r is a step at t = 0, as in PythonVRFT's test
    N = 100
    y = 1 - 0.9 ** np.arange(1, N + 1)                       # 0.1 q^-1 / (1 - 0.9 q^-1) from rest
    e = Experiment(np.ones(N), y, Ts=0.01)
    assert e.N == N and not e.periodic
    Experiment(np.r_[0.0, np.ones(N - 1)], np.r_[0.0, y[:-1]])   # the step one sample later


def test_output_identically_zero_is_refused(r):
    with pytest.raises(InputError, match="`y` is identically zero"):
        Experiment(r, np.zeros(r.size), period=31)


def test_signals_are_copied_and_read_only(r):
    y = np.roll(r, 1)
    r_in, y_in = r.copy(), y.copy()
    e = Experiment(r_in, y_in, period=31)
    avg = e.averaged["y"].copy()
    r_in[:] = 0.0
    y_in[0] = np.nan                                          # would bypass the NaN check if it were shared
    np.testing.assert_array_equal(e.r, r)
    np.testing.assert_array_equal(e.y, y)
    for x in (e.r, e.y, e.averaged["y"], e.dft["Y"]):
        assert not x.flags.writeable
        with pytest.raises(ValueError):
            x[0] = 1.0
    np.testing.assert_array_equal(e.averaged["y"], avg)
    c = Experiment(r, y, u1=np.roll(r, 2))
    assert not c.u1.flags.writeable and not c.u2.flags.writeable


def test_read_only_after_pickling(r):
    import pickle

    e = Experiment(r, np.roll(r, 1), period=31)
    e.averaged
    e2 = pickle.loads(pickle.dumps(e))
    assert not e2.y.flags.writeable and not e2.averaged["y"].flags.writeable
    np.testing.assert_array_equal(e2.averaged["y"], e.averaged["y"])


def test_u2_must_equal_u1_plus_r(rng, r):
    u1 = rng.standard_normal(r.size)
    y = rng.standard_normal(r.size)
    with pytest.raises(InputError, match=r"`u2` must equal `u1 \+ r`"):
        Experiment(r, y, u1=u1, u2=u1)
    # a rounding-level mismatch is accepted
    Experiment(r, y, u1=u1, u2=u1 + r + 1e-12)
    # the tolerance is relative: the same signals in other units
    with pytest.raises(InputError, match=r"`u2` must equal `u1 \+ r`"):
        Experiment(1e-9 * r, y, u1=1e-9 * u1, u2=1e-9 * (u1 + r) + 1e-12)


# --- bad input (issue 15) -----------------------------------------------------------------------------------------

@pytest.mark.parametrize("x, exc, match", [
    ("abc", InputTypeError, r"`r` is a str .*Experiment\.from_csv"),
    (b"ab", InputTypeError, r"`r` is a bytes"),
    (["a", "b", "c"], InputTypeError, r"`r` must be an array of numbers.*str"),
    ([object()] * 3, InputTypeError, r"`r` must be an array of numbers.*object"),
    ([[1, 2], [3]], InputTypeError, r"`r` must be an array of numbers"),
    (np.array([1, 2, 3]) * 1j, InputError, r"`r` is complex \(imaginary part up to 3, at sample 2\)"),
    (np.array([1.0, -1.0, 2.0]) * 1e61, InputError, r"`r` reaches 2e\+61.*overflow"),
    (np.array([1.0, -1.0, 2.0]) * 1e-61, InputError, r"`r` reaches 2e-61.*underflow"),
])
def test_bad_signal_values(x, exc, match):
    with pytest.raises(exc, match=match):
        Experiment(x, np.ones(3))


def test_signals_with_a_rounding_level_imaginary_part_are_real(r):
    e = Experiment(r + 1e-17j, r.astype(complex))
    assert e.r.dtype == float and e.y.dtype == float


def test_scale_limits_are_wide():
    r = signals.prbs(5, periods=2)
    for s in (1e-50, 1e-12, 1e12, 1e50):
        Experiment(s * r, s * np.roll(r, 1), period=31)


@pytest.mark.parametrize("Ts, exc", [("0.1", InputTypeError), (None, InputTypeError), ([0.1], InputTypeError),
                                     (True, InputTypeError), (-1.0, InputError), (np.inf, InputError)])
def test_bad_sampling_time(r, Ts, exc):
    with pytest.raises(exc, match="`Ts`"):
        Experiment(r, r, Ts=Ts)


def test_numpy_scalars_are_accepted(r):
    e = Experiment(r, r, Ts=np.float32(0.5), period=np.int64(31))
    assert e.Ts == 0.5 and isinstance(e.Ts, float) and e.period == 31 and isinstance(e.period, int)
    with pytest.raises(InputError, match="`period` must be an integer"):
        Experiment(r, r, period=np.nan)


def test_period_is_checked_in_the_constructor(rng):
    x = rng.standard_normal(93)
    with pytest.raises(InputError, match=r"`r` is not periodic with period 31: period 1 \(samples 31:62\).*leave "
                                         r"`period` out"):
        Experiment(x, x, period=31)
    r2 = signals.prbs(5, periods=6)                           # period 31, declared as 62: fine (it repeats)
    Experiment(r2, r2, period=62)
    with pytest.raises(InputError, match=r"not periodic with period 6.*repeats every 31 samples: period=31\?"):
        Experiment(r2, r2, period=6)
    Experiment(x[:31], x[:31], period=31)                     # one period: nothing to compare
