"""Tests of ddmrc.exceptions: the hierarchy that lets generic handlers keep working."""

import pytest

import ddmrc
from ddmrc import exceptions


def test_hierarchy():
    assert issubclass(ddmrc.InputError, ddmrc.DDMRCError) and issubclass(ddmrc.InputError, ValueError)
    assert issubclass(ddmrc.InputTypeError, ddmrc.DDMRCError) and issubclass(ddmrc.InputTypeError, TypeError)
    assert issubclass(ddmrc.InfeasibleError, ddmrc.DDMRCError)
    assert issubclass(ddmrc.SolverError, ddmrc.DDMRCError)
    assert not issubclass(ddmrc.InfeasibleError, ValueError)
    assert set(exceptions.__all__) == {"DDMRCError", "InputError", "InputTypeError", "InfeasibleError",
                                       "SolverError"}


def test_input_errors_are_caught_as_value_errors():
    with pytest.raises(ValueError):
        ddmrc.qtf([1], [1], -1)
    with pytest.raises(TypeError):
        ddmrc.systems.as_tf(object(), Ts=1)
