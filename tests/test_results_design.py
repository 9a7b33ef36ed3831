"""The one design tail (ddmrc.design): every estimator's *_problem builds a DesignProblem, design() solves it."""

import numpy as np
import pytest

import ddmrc
from ddmrc import design, plants, signals, structures, systems
from ddmrc.correlation import correlation_problem
from ddmrc.errors_in_variables import eiv_problem
from ddmrc.modelbased import FIRModel, model_based_problem
from ddmrc.solve import LinearProblem
from ddmrc.virtual_reference import vrft_problem

G = ddmrc.qtf([0, 0.3], [1, -0.7], 1)
K = structures.integral(2)
M, _ = systems.closed_loop(G, structures.integral(1).controller([0.8, -0.5]))


@pytest.fixture(scope="module")
def exp():
    return plants.open_loop_experiment(plants.LinearPlant(G), signals.prbs(6, 4), period=63, snr=20, seed=2)


def _problems(exp):
    return {"cbt": correlation_problem(exp, M, K, l1=20), "vrft": vrft_problem(exp, M, K),
            "eiv": eiv_problem(exp, M, K), "model_based": model_based_problem(exp, M, K)}


def test_every_problem_has_one_shape(exp):
    for name, prob in _problems(exp).items():
        assert isinstance(prob, design.DesignProblem), name
        assert isinstance(prob.least_squares, LinearProblem)
        assert prob.structure is K and prob.Ts == exp.Ts and prob.n_params == K.n_params
        assert prob.Ms is M                                 # open-loop data: Ms defaults to M
        assert prob.experiment.periodic
        rho = np.linspace(0.1, 0.3, K.n_params)
        assert prob.criterion(rho) == prob.least_squares.criterion(rho)
        text = repr(prob)
        assert text.startswith("DesignProblem(") and "A " in text and "\n" not in text


def test_problems_unpack_as_before(exp):
    probs = _problems(exp)
    p, lags, lname = probs["cbt"]
    assert p is probs["cbt"].least_squares and lname == "exact (2.45)"
    np.testing.assert_array_equal(lags, np.arange(-20, 21))
    p, kind = probs["vrft"]
    assert kind == "least squares" and probs["vrft"][0] is p
    p, info = probs["eiv"]
    assert set(info) >= {"R0_hat", "r_bar", "filtering", "n_periods"}
    p, model, y_theta = probs["model_based"]
    assert isinstance(model, FIRModel) and y_theta.shape == (exp.period,)
    assert len(probs["model_based"]) == 3


@pytest.mark.parametrize("name", ["cbt", "vrft", "eiv", "model_based"])
@pytest.mark.parametrize("delta_N", [None, "tight"])
def test_design_is_the_estimators_tail(exp, name, delta_N):
    kw = {"l1": 20} if name == "cbt" else {}
    fn = getattr(ddmrc, name)
    free = fn(exp, M, K, **kw)
    dN, res = None, free
    if delta_N is not None:                            # a bound just below the free design's delta-hat
        for f in (0.95, 0.98, 0.995):
            try:
                dN = f * free.delta_hat
                res = fn(exp, M, K, delta_N=dN, **kw)
                break
            except ddmrc.InfeasibleError:
                continue
    else:
        res = fn(exp, M, K, **kw)
    again = design.design(_problems(exp)[name], delta_N=dN)
    np.testing.assert_array_equal(again.rho, res.rho)
    assert again.criterion == res.criterion and again.delta_hat == res.delta_hat
    assert again.method == res.method and again.status == res.status
    if dN is not None:
        assert res.delta_hat <= dN * (1 + 1e-6) and res.constraint_active
    assert res.info["problem"] is not None and set(res.timings) == {"reduce", "solve", "total"}


def test_design_checks_its_arguments(exp):
    prob = correlation_problem(exp, M, K, l1=20)
    with pytest.raises(ddmrc.InputError, match="form"):
        design.design(prob, form="cones")
    with pytest.raises(ddmrc.InputError, match="estimate"):
        design.design(prob, estimate="maybe")
    with pytest.raises(ddmrc.InputError):
        design.design(prob, delta_N=1.5)


def test_lmi_form_needs_open_loop_periodic_data():
    rng = np.random.default_rng(1)
    e = plants.open_loop_experiment(plants.LinearPlant(G), rng.standard_normal(400))
    prob = correlation_problem(e, M, K, l1=10)
    assert prob.l2 == 10 and not prob.experiment.periodic
    with pytest.raises(ddmrc.InputError, match="lmi"):
        design.design(prob, delta_N=0.9, form="lmi")
