"""The NLP back-ends on standard problems with known optima (Hock & Schittkowski, *Test Examples for
Nonlinear Programming Codes*, 1981), independent of deconfliction."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import pytest

from deconflict_opt import InvalidInputError, InvalidTypeError, SolverOptions
from deconflict_opt.optimiser.backends import NLPSolve, backend, ipopt, slsqp, sqp, sqpmethod
from deconflict_opt.optimiser.formulation import CompiledNLP
from deconflict_opt.status import Status


class PlainNLP(CompiledNLP):
    """``min f(x) s.t. g(x) <= 0`` with the one parameter the back-ends expect: the objective's scale."""

    def __init__(self, f, g, x) -> None:
        p = ca.SX.sym("p", 1)
        self._compile(x, p, f, p[0], g)


@dataclass(frozen=True)
class Known:
    """A test problem, its start, bounds and its optimum."""

    name: str
    nlp: PlainNLP
    x0: tuple[float, ...]
    lbx: tuple[float, ...]
    ubx: tuple[float, ...]
    x_star: tuple[float, ...]
    f_star: float


def _hs21() -> Known:
    x = ca.SX.sym("x", 2)
    return Known("HS21", PlainNLP(0.01 * x[0] ** 2 + x[1] ** 2 - 100.0, 10.0 - 10.0 * x[0] + x[1], x),
                 (-1.0, -1.0), (2.0, -50.0), (50.0, 50.0), (2.0, 0.0), -99.96)


def _hs35() -> Known:
    x = ca.SX.sym("x", 3)
    f = 9 - 8 * x[0] - 6 * x[1] - 4 * x[2] + 2 * x[0] ** 2 + 2 * x[1] ** 2 + x[2] ** 2 + 2 * x[0] * x[1] + 2 * x[0] * x[2]
    return Known("HS35", PlainNLP(f, x[0] + x[1] + 2 * x[2] - 3, x), (0.5, 0.5, 0.5), (0, 0, 0), (np.inf,) * 3,
                 (4 / 3, 7 / 9, 4 / 9), 1 / 9)


def _hs43() -> Known:  # (Rosen-Suzuki)
    x = ca.SX.sym("x", 4)
    f = x[0] ** 2 + x[1] ** 2 + 2 * x[2] ** 2 + x[3] ** 2 - 5 * x[0] - 5 * x[1] - 21 * x[2] + 7 * x[3]
    g = ca.vertcat(x[0] ** 2 + x[1] ** 2 + x[2] ** 2 + x[3] ** 2 + x[0] - x[1] + x[2] - x[3] - 8,
                   x[0] ** 2 + 2 * x[1] ** 2 + x[2] ** 2 + 2 * x[3] ** 2 - x[0] - x[3] - 10,
                   2 * x[0] ** 2 + x[1] ** 2 + x[2] ** 2 + 2 * x[0] - x[1] - x[3] - 5)
    return Known("HS43", PlainNLP(f, g, x), (0, 0, 0, 0), (-np.inf,) * 4, (np.inf,) * 4, (0, 1, 2, -1), -44.0)


PROBLEMS = [_hs21(), _hs35(), _hs43()]
BACKENDS = {"ipopt": ipopt.solve, "sqp": lambda problem: sqp.solve(problem, sqp.SqpOptions("daqp")),
            "slsqp": slsqp.solve}
WITH_OPTIONS = {"ipopt": ipopt.solve, "sqp": lambda problem, options: sqp.solve(problem, sqp.SqpOptions("daqp", options)),
                "sqpmethod": sqpmethod.solve}
"""The back-ends of the user's methods, which take :class:`SolverOptions`."""


def _problem(known: Known) -> NLPSolve:
    return NLPSolve(known.nlp, np.array(known.x0, float), np.array([1.0]), np.array(known.lbx, float),
                    np.array(known.ubx, float))


@pytest.mark.parametrize("backend", sorted(BACKENDS))
@pytest.mark.parametrize("known", PROBLEMS, ids=lambda k: k.name)
def test_backend_reaches_the_known_optimum(known, backend):
    res = BACKENDS[backend](_problem(known))
    assert res.status is Status.OPTIMAL, res.reason
    assert res.objective == pytest.approx(known.f_star, rel=1e-6, abs=1e-8)
    assert res.x == pytest.approx(np.array(known.x_star), abs=1e-4)
    assert float(np.max(known.nlp.constraints(res.x, [1.0]).full())) <= 1e-8  # feasible: SLSQP keeps a margin inside


def test_slsqp_reports_a_failure_as_a_status_not_an_exception():
    x = ca.SX.sym("x", 1)  # x >= 1 and x <= -1: incompatible constraints
    nlp = PlainNLP(x[0] ** 2, ca.vertcat(1 - x[0], x[0] + 1), x)
    res = slsqp.solve(NLPSolve(nlp, np.array([0.0]), np.array([1.0]), np.array([-10.0]), np.array([10.0])))
    assert res.status is not Status.OPTIMAL
    assert res.reason


def _solved(known: Known, backend: str, options: SolverOptions):
    return WITH_OPTIONS[backend](_problem(known), options)


@pytest.mark.parametrize("backend", sorted(WITH_OPTIONS))
def test_max_iter_reaches_the_solver(backend):
    known = PROBLEMS[2]
    full = _solved(known, backend, SolverOptions())
    assert full.status is Status.OPTIMAL and full.iterations > 2, full.reason
    cut = _solved(known, backend, SolverOptions(max_iter=2))
    assert cut.status is Status.ITERATION_LIMIT, cut.reason
    assert cut.iterations == 2 * (2 if backend == "ipopt" else 1)  # (IPOPT tries a fixed barrier after the limit)


@pytest.mark.parametrize("backend", sorted(WITH_OPTIONS))
def test_a_looser_tolerance_stops_no_later_near_the_optimum(backend):
    known = PROBLEMS[2]  # (converging superlinearly, they stop at the same iterate: fewer iterations in test_optimiser)
    tight, loose = (_solved(known, backend, SolverOptions(tol=tol)) for tol in (None, 1e-3))
    assert tight.status is loose.status is Status.OPTIMAL
    assert loose.iterations <= tight.iterations
    assert loose.objective == pytest.approx(known.f_star, rel=1e-3)


@pytest.mark.parametrize(("fields", "error", "words"), [
    ({"tol": 0.0}, InvalidInputError, "SolverOptions.tol must be > 0, got 0.0"),
    ({"tol": float("nan")}, InvalidInputError, "SolverOptions.tol must be finite"),
    ({"tol": "1e-6"}, InvalidTypeError, "SolverOptions.tol must be a real number"),
    ({"max_iter": 0}, InvalidInputError, "SolverOptions.max_iter must be >= 1, got 0"),
    ({"max_iter": 2.5}, InvalidTypeError, "SolverOptions.max_iter must be an integer, got 2.5"),
    ({"max_iter": True}, InvalidTypeError, "SolverOptions.max_iter must be an integer, got True"),
])
def test_bad_solver_options_name_the_field(fields, error, words):
    with pytest.raises(error, match=words.replace(".", r"\.").replace("(", r"\(")):
        SolverOptions(**fields)


def test_the_registry_names_each_backend_with_its_options():
    """Every registered back-end solves HS43 through the registry with its own default options; an unknown
    name is the library's error naming the known ones."""
    from deconflict_opt.errors import InvalidInputError

    for name, options in (("ipopt", SolverOptions), ("sqp", sqp.SqpOptions), ("sqpmethod", SolverOptions),
                          ("slsqp", slsqp.SlsqpOptions)):
        chosen = backend(name)
        assert chosen.name == name and chosen.options is options
        options = sqp.SqpOptions("daqp") if name == "sqp" else None
        res = chosen(_problem(PROBLEMS[2]), options)
        assert res.status is Status.OPTIMAL and res.objective == pytest.approx(PROBLEMS[2].f_star, rel=1e-6)
    with pytest.raises(InvalidInputError, match="back-end must be one of"):
        backend("nonsense")
