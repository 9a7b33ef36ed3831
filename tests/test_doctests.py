"""The Examples sections of the docstrings run and print what they say (``make doctest`` runs the same)."""

import doctest
import importlib
import pkgutil

import pytest

import ddmrc

MODULES = sorted(m.name for m in pkgutil.walk_packages(ddmrc.__path__, "ddmrc."))


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    flags = doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS
    result = doctest.testmod(module, optionflags=flags, verbose=False)
    assert result.failed == 0, f"{result.failed} docstring example(s) of {name} failed (run make doctest)"
