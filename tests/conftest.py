"""Shared pytest configuration: headless matplotlib and hypothesis profiles.

Profiles (select with ``HYPOTHESIS_PROFILE=<name>``):

* ``default``: 25 examples per property, no deadline (the solvers' first call is slow);
* ``ci``: the same, derandomised, so that CI runs are reproducible;
* ``thorough``: 200 examples, for a local run before a release.
"""

import os

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from hypothesis import HealthCheck, settings  # noqa: E402

_common = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
settings.register_profile("default", max_examples=25, **_common)
settings.register_profile("ci", max_examples=25, derandomize=True, **_common)
settings.register_profile("thorough", max_examples=200, **_common)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))


@pytest.fixture
def rng():
    """A fixed-seed generator, so that every test sees the same "random" data on every run."""
    return np.random.default_rng(20100101)


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")
