"""Meta-tests of the public API: documented, light to import, doctests true."""

import doctest
import importlib
import inspect
import pkgutil
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import deconflict_opt
from deconflict_opt import analytic

MODULES = sorted(m.name for m in pkgutil.walk_packages(deconflict_opt.__path__, "deconflict_opt."))


def _public(module):
    return [(name, getattr(module, name)) for name in module.__all__]


@pytest.mark.parametrize("name,obj", _public(deconflict_opt) + _public(analytic), ids=lambda x: x if isinstance(x, str) else type(x).__name__)
def test_every_public_name_is_documented(name, obj):
    if inspect.ismodule(obj) or inspect.isclass(obj) or callable(obj):
        assert inspect.getdoc(obj), f"{name} has no docstring"


@pytest.mark.parametrize("module", MODULES)
def test_doctests(module):
    mod = importlib.import_module(module)
    result = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0


def test_import_is_light_and_analytic_needs_numpy_only():
    code = ("import sys, deconflict_opt, deconflict_opt.analytic, deconflict_opt.braking;"
            "heavy = [m for m in ('casadi', 'scipy', 'matplotlib', 'control', 'qpsolvers', 'osqp') if m in sys.modules];"
            "print(','.join(heavy))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == ""


def test_unknown_attribute():
    with pytest.raises(AttributeError):
        deconflict_opt.does_not_exist  # noqa: B018


def test_lint_finds_no_real_errors():
    root = Path(__file__).resolve().parents[1]
    ruff = shutil.which("ruff") or str(Path(sys.executable).with_name("ruff"))
    out = subprocess.run([ruff, "check", "deconflict_opt", "validation", "benchmarks", "tests"], cwd=root,
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


def test_a_warning_from_the_library_fails_the_tests():
    # (pyproject's filterwarnings: what the library warns about is a defect, not noise; others' warnings pass)
    import warnings

    with pytest.raises(UserWarning, match="from the library"):
        warnings.warn_explicit("from the library", UserWarning, "solver.py", 1, module="deconflict_opt.optimiser.solver")
    with warnings.catch_warnings(record=True) as seen:  # (the configured filters kept, not reset)
        warnings.warn_explicit("from elsewhere", UserWarning, "other.py", 1, module="somebody_else")
    assert [str(w.message) for w in seen] == ["from elsewhere"]
