"""The architecture of ddmrc, checked from its source (``ast``; nothing here runs the library's numerics).

* ``import ddmrc`` is light: it loads neither the solvers (cvxpy), nor the robot simulator (pybullet), nor the
  plotting and drawing tools (matplotlib, schemdraw), nor the book-only code (``ddmrc.book``). Checked in a fresh
  interpreter through ``sys.modules`` (a wall-clock limit would fail on a busy machine; the import takes a few
  milliseconds because every public name is loaded on first use, PEP 562).
* No module imports another module's private (``_underscore``) name, neither ``from m import _name`` nor
  ``m._name`` on an imported ddmrc module, and no module calls a private method that a ddmrc class of another
  module defines (``obj._method`` with ``_method`` defined only elsewhere).
* No function or class that a package of ddmrc exposes has the name of one of its submodules.
* No module over 800 lines.
* Only the solver layer ``ddmrc/solve`` imports cvxpy.
* Every module that the contributors page (``book/contributing.md``) names exists.
"""

import ast
import importlib
import inspect
import pkgutil
import re
import subprocess
import sys
from pathlib import Path

import pytest

import ddmrc
import ddmrc.book

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "ddmrc"
FILES = sorted(PACKAGE.rglob("*.py"))

MAX_LINES = 800


#: Modules that may import cvxpy besides the solver layer ddmrc/solve (bounds and stability were the last, now
#: moved into it in issue 16). Keep it empty.
CVXPY_ALLOWANCE = set()

#: Not loaded by ``import ddmrc``.
HEAVY = ("cvxpy", "pybullet", "schemdraw", "matplotlib", "ddmrc.book", "sphinx")


def _rel(path):
    return path.relative_to(ROOT).as_posix()


def _modname(path):
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_module(dotted):
    """True if ``dotted`` (``ddmrc.x.y``) is a module file or a package directory."""
    p = ROOT.joinpath(*dotted.split("."))
    return p.with_suffix(".py").is_file() or (p / "__init__.py").is_file()


def _source_of(path, node):
    """The absolute module name of an ``ImportFrom`` in ``path``."""
    if node.level == 0:
        return node.module or ""
    base = _modname(path).split(".")
    if path.name != "__init__.py":
        base = base[:-1]
    base = base[:len(base) - node.level + 1]
    return ".".join(base + ([node.module] if node.module else []))


def _private(name):
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _dotted(node):
    """``a.b.c`` of an Attribute/Name chain, or None."""
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if not isinstance(node, ast.Name):
        return None
    return ".".join([node.id, *reversed(parts)])


TREES = {path: ast.parse(path.read_text(encoding="utf-8")) for path in FILES}


def _private_methods_by_module():
    """{module: private method names defined in the bodies of its classes}."""
    out = {}
    for path, tree in TREES.items():
        names = set()
        for cls in (n for n in ast.walk(tree) if isinstance(n, ast.ClassDef)):
            for item in cls.body:
                if isinstance(item, (ast.FunctionDef, ast.AsyncFunctionDef)) and _private(item.name):
                    names.add(item.name)
                elif isinstance(item, (ast.Assign, ast.AnnAssign)):
                    targets = item.targets if isinstance(item, ast.Assign) else [item.target]
                    names.update(t.id for t in targets if isinstance(t, ast.Name) and _private(t.id))
        out[_rel(path)] = names
    return out


def private_imports():
    """[(importer, name, line)]: private names of other ddmrc modules used by each module."""
    methods = _private_methods_by_module()
    found = []
    for path, tree in TREES.items():
        me, rel = _modname(path), _rel(path)
        modules = {}                                         # local name -> ddmrc module it is bound to
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                src = _source_of(path, node)
                if src.split(".")[0] != "ddmrc":
                    continue
                for alias in node.names:
                    if _is_module(f"{src}.{alias.name}"):
                        modules[alias.asname or alias.name] = f"{src}.{alias.name}"
                    elif _private(alias.name) and src != me:
                        found.append((rel, alias.name, node.lineno))
            elif isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name.split(".")[0] == "ddmrc":
                        modules[alias.asname or alias.name.split(".")[0]] = alias.asname and alias.name or "ddmrc"
        own = methods[rel]
        elsewhere = set().union(*(v for k, v in methods.items() if k != rel)) - own
        for node in ast.walk(tree):
            if not isinstance(node, ast.Attribute) or not _private(node.attr):
                continue
            chain = _dotted(node.value)
            if chain is not None:
                head, *rest = chain.split(".")
                if head in modules and _is_module(".".join([modules[head], *rest])):
                    found.append((rel, f"{chain}.{node.attr}", node.lineno))
                    continue
                if head in ("self", "cls") and not rest:
                    continue
            if node.attr in elsewhere:
                found.append((rel, node.attr, node.lineno))
    return found


def test_import_ddmrc_is_light():
    code = ("import sys, ddmrc; heavy = %r; "
            "print([m for m in sys.modules if m in heavy or m.split('.')[0] in heavy or m.startswith('ddmrc.book')])"
            % (HEAVY,))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]", f"import ddmrc loads {out.stdout.strip()}"


def test_no_private_imports():
    found = private_imports()
    assert not found, ("modules use private names of other ddmrc modules (make the name public in one place, "
                       "or keep it inside its module):\n" + "\n".join(f"{a}:{line}: {n}" for a, n, line in found))


def test_private_import_rule():
    """The scanner itself, on the rule's cases."""
    global TREES
    saved = TREES
    fake = PACKAGE / "_architecture_probe.py"
    TREES = {**saved, fake: ast.parse("from .systems import _coeffs, qtf\nfrom . import systems as S\n"
                                      "x = S._check_Ts\ny = systems_obj._fine\nz = self._own\n")}
    try:
        found = {(n, line) for a, n, line in private_imports() if a == _rel(fake)}
    finally:
        TREES = saved
    assert found == {("_coeffs", 1), ("S._check_Ts", 3)}


def _packages():
    return ["ddmrc"] + sorted(m.name for m in pkgutil.walk_packages([str(PACKAGE)], "ddmrc.") if m.ispkg)


@pytest.mark.parametrize("package", _packages())
def test_no_name_shadows_a_submodule(package):
    pkg = importlib.import_module(package)
    submodules = {m.name for m in pkgutil.iter_modules(pkg.__path__)}
    names = set(getattr(pkg, "__all__", [])) | {n for n in vars(pkg) if not n.startswith("_")}
    shadows = sorted(n for n in names & submodules
                     if (inspect.isroutine(getattr(pkg, n)) or inspect.isclass(getattr(pkg, n))))
    assert not shadows, f"{package}: functions or classes named like its submodules: {shadows}"


def test_module_sizes():
    sizes = {_rel(p): len(p.read_text(encoding="utf-8").splitlines()) for p in FILES}
    over = {f: n for f, n in sizes.items() if n > MAX_LINES}
    assert not over, f"over {MAX_LINES} lines (split into a subpackage of focused modules): {over}"


def test_only_the_solver_layer_imports_cvxpy():
    importers = set()
    for path, tree in TREES.items():
        for node in ast.walk(tree):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) and node.level == 0 else [])
            if any(n.split(".")[0] == "cvxpy" for n in names):
                importers.add(_rel(path))
    outside = sorted(f for f in importers if not (f == "ddmrc/solve.py" or f.startswith("ddmrc/solve/"))
                     and f not in CVXPY_ALLOWANCE)
    assert not outside, f"cvxpy imported outside ddmrc/solve: {outside} (pose the problem, let ddmrc.solve solve it)"


CONTRIBUTING = ROOT / "book" / "contributing.md"
_NAMED = re.compile(r"`(ddmrc(?:\.\w+)*)(?:\(\))?`")


def test_contributors_page_names_exist():
    names = sorted(set(_NAMED.findall(CONTRIBUTING.read_text(encoding="utf-8"))))
    assert names, "book/contributing.md names no module"
    missing = []
    for name in names:
        if _is_module(name):
            continue
        parent, _, attr = name.rpartition(".")
        if not (parent and _is_module(parent) and hasattr(importlib.import_module(parent), attr)):
            missing.append(name)
    assert not missing, f"book/contributing.md names modules or objects that do not exist: {missing}"


@pytest.mark.parametrize("old", ["report", "precision", "diagrams"])
def test_old_book_names_still_work(old):
    assert getattr(ddmrc, old) is getattr(ddmrc.book, old)
