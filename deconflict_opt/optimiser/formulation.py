"""The instantaneous manoeuvre as a nonlinear program, built once per problem structure.

Each UAV allowed to turn has a course change ``θ_i`` (rad), each UAV allowed to change speed an
evasion speed ``V_i``; both take effect at t = 0 and hold (the analytic method's assumption, exact
for ``Vehicle.ideal()``). Every pair ``(a, b)`` keeps ``D_min >= d_min`` *in continuous time* through
one smooth constraint: its relative velocity stays outside the collision cone on the chosen passing
side ``j`` (see :mod:`deconflict_opt.analytic.cone`),

    s_j [V_a sin(K_a - γ_j) - V_b sin(K_b - γ_j)] <= 0,

which is exact for straight-line motion, has no degeneracy at zero relative velocity, and makes
the passing side a *parameter*: the discrete choice is enumerated without rebuilding anything.
Geometry, programme motion, weights and sides are all parameters, so one compiled NLP per
structure (number of UAVs, which may turn, which may change speed) serves every encounter.
"""

from __future__ import annotations

import functools
import math
import threading
import time
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from . import nlp_cache
from ..dynamics import SpeedLaw
from .choices import Side
from ..options import OWN_RULES, SolverOptions


class SeparationRows:
    """The separation constraints of a structure of ``n`` UAVs and ``zones`` keep-out zones (both models)."""

    n: int
    zones: int

    @cached_property
    def pairs(self) -> tuple[tuple[int, int], ...]:
        return tuple((a, b) for a in range(self.n) for b in range(a + 1, self.n))

    @cached_property
    def rows(self) -> tuple[tuple[int, int], ...]:
        """One separation constraint each: the pairs, then (UAV, -1) for every keep-out zone and UAV
        (a zone is a motionless obstacle)."""
        return self.pairs + tuple((i, -1) for _ in range(self.zones) for i in range(self.n))


@dataclass(frozen=True)
class Structure(SeparationRows):
    """What the compiled NLP depends on."""

    turn: tuple[bool, ...]
    speed: tuple[bool, ...]
    zones: int = 0

    @property
    def n(self) -> int:
        return len(self.turn)

    @property
    def n_vars(self) -> int:
        return sum(self.turn) + sum(self.speed)


@dataclass(frozen=True)
class Parameters:
    """Numeric data of one encounter in the NLP's layout (all arrays; angles in radians)."""

    course0: np.ndarray
    speed0: np.ndarray
    course_weight: np.ndarray
    speed_weight: np.ndarray
    gamma: np.ndarray
    sign: np.ndarray
    objective_scale: float = 1.0

    def vector(self) -> np.ndarray:
        return np.concatenate([self.course0, self.speed0, self.course_weight, self.speed_weight,
                               self.gamma, self.sign, [self.objective_scale]])


@dataclass(frozen=True)
class SolveSetup:
    """The data of one NLP solve: the compiled NLP, start, parameters, bounds; ``key`` identifies the
    discrete choice (with the passing sides); ``laws`` and ``scale`` (physical variable = solver's
    variable × scale) belong to the dynamic model."""

    nlp: CompiledNLP
    x0: np.ndarray
    p: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray
    key: tuple
    laws: tuple[SpeedLaw, ...] = ()
    scale: np.ndarray | None = None


IPOPT_DEFAULTS = SolverOptions(tol=1e-10, max_iter=200)
SQPMETHOD_DEFAULTS = SolverOptions(tol=1e-12, max_iter=30)
"""The back-ends' stopping rules where the user's :class:`.SolverOptions` leave them None."""
OBJECTIVE_FLOOR = 1e-12
"""A start's objective below this many times the weights' size is not used to scale the NLP (the programme
itself, f = 0): :func:`objective_scale`."""


def objective_scale(f0: float, unit: float) -> float:
    """What the solvers divide the objective by: the start's objective ``f0``, or when that is (nearly)
    zero, ``unit``, the weights' own size (a positive number proportional to them).

    Both scale with the weights, so that multiplying every weight by a constant leaves the NLP the
    solvers see unchanged: with a fixed fallback, tiny weights (1e-12) left f ~ 1e-14, below IPOPT's
    tolerances, which stopped at once ("optimal", tens of times too costly).
    """
    return f0 if f0 > OBJECTIVE_FLOOR * unit else unit


@dataclass(frozen=True)
class SolverStart:
    """Where an NLP solve may start from: a solution of one discrete choice (its solver variables ``x``
    at parameters ``p``, and ``key``, the passing sides with the setup key), with the multipliers and the
    SQP's Hessian it ended with when known; or another choice's solution by name (``values``). A
    Resolution keeps its own (:attr:`.Resolution.warm`), with its choice's ``sides``, speed ``laws`` and
    ``exit_lag``, for re-planning."""

    key: tuple | None = None
    x: np.ndarray | None = None
    p: np.ndarray | None = None
    lam_g: np.ndarray | None = None
    lam_x: np.ndarray | None = None
    hessian: np.ndarray | None = None
    values: Mapping[tuple[int, str], float] | None = None
    """Physical values by (UAV, variable name), the windows' by (-1, name)."""
    sides: tuple[Side, ...] = ()
    laws: tuple[SpeedLaw, ...] = ()
    exit_lag: float = 1.0

    def multipliers_for(self, key: tuple) -> SolverStart | None:
        """This start when it holds multipliers of the choice ``key`` (its sides and setup key), else None."""
        return self if self.lam_g is not None and self.key == key else None


def warm_choice(previous: SolverStart | None, structure) -> tuple | None:
    """The setup key (structure first) of a solution's start when it is of ``structure``, else None."""
    if previous is None or previous.key is None or previous.key[1][0] != structure:
        return None
    return previous.key[1]


@dataclass(frozen=True)
class Expressions:
    """An NLP ``min f(x, p) s.t. g(x, p) <= 0`` as CasADi SX expressions: the objective as the solvers see
    it (over its scale, with any regularisation) and the constraints."""

    x: ca.SX
    p: ca.SX
    f: ca.SX
    g: ca.SX

    def nlpsol_problem(self) -> dict[str, ca.SX]:
        """The problem as ``casadi.nlpsol`` takes it."""
        return {"x": self.x, "p": self.p, "f": self.f, "g": self.g}


class Buffered:
    """A compiled CasADi function evaluated in preallocated numpy arrays through its ``FunctionBuffer``.

    ``Function.__call__`` converts every argument to a DM and every result back, in Python: about
    0.15 ms a call for the derivatives of a few UAVs, more than their evaluation. Here the arguments
    are copied into fixed arrays and the results read from others. Each thread has its own buffers
    (the study may solve in threads); sparse results are scattered into dense arrays.
    """

    def __init__(self, function: ca.Function) -> None:
        self.function = function
        self.names = function.name_out()
        self._checked = not function.is_a("SXFunction")  # (an expression's evaluation cannot fail; a solver's can)
        self._local = threading.local()

    def _buffers(self):
        local = self._local
        if not hasattr(local, "evaluate"):
            f = self.function
            buffer, local.evaluate = f.buffer()
            local.args = [np.zeros(f.nnz_in(k)) for k in range(f.n_in())]
            local.results = [np.zeros(f.nnz_out(k)) for k in range(f.n_out())]
            for k, arg in enumerate(local.args):
                buffer.set_arg(k, memoryview(arg))
            for k, res in enumerate(local.results):
                buffer.set_res(k, memoryview(res))
            local.buffer = buffer  # (it must outlive the views it was given)
            local.layout = [_dense_layout(f.sparsity_out(k)) for k in range(f.n_out())]
        return local

    def __call__(self, *args) -> list[np.ndarray]:
        """The results (dense arrays, fresh copies) at the arguments (dense, as the function's inputs)."""
        local = self._buffers()
        for arg, value in zip(local.args, args):
            arg[:] = np.ravel(value, order="F")
        local.evaluate()
        if self._checked and local.buffer.ret() != 0:
            raise RuntimeError(f"evaluation of {self.function.name()!r} failed")
        out = []
        for res, (shape, flat) in zip(local.results, local.layout):
            if flat is None:
                out.append(res.reshape(shape, order="F").copy())
            else:
                dense = np.zeros(shape[0] * shape[1])
                dense[flat] = res
                out.append(dense.reshape(shape))
        return out

    def named(self, *args) -> dict[str, np.ndarray]:
        """The results by name."""
        return dict(zip(self.names, self(*args)))

    def stats(self) -> dict:
        """The statistics of this thread's last evaluation (a solver's status and iterations)."""
        return self._buffers().buffer.stats()


def _dense_layout(sparsity: ca.Sparsity):
    """Shape of a result, and where its nonzeros go in the row-major dense array (None when dense; row-major
    as numpy and the QP solvers like it)."""
    if sparsity.is_dense():
        return sparsity.shape, None
    rows, cols = sparsity.get_triplet()
    return sparsity.shape, np.array(rows, dtype=int) * sparsity.size2() + np.array(cols, dtype=int)


def _built_lazily(buffered: bool = False, stored: bool = False):
    """A cached property of a :class:`CompiledNLP` from a method building a CasADi Function (a solver or
    derivatives). Its first evaluation is timed into ``lazy_build_time``, so that solves can report it as
    build, not solve, time; ``buffered`` wraps the Function in :class:`Buffered`; ``stored`` keeps it in
    the NLP's cache entry (loaded from there when an earlier process built it)."""
    def decorate(method):
        @functools.wraps(method)
        def timed(self):
            start = time.perf_counter()
            build = functools.partial(method, self)
            function = self._artefact(method.__name__.lstrip("_"), build) if stored else build()
            self.lazy_build_time += time.perf_counter() - start
            return Buffered(function) if buffered else function
        return cached_property(timed)
    return decorate


class CompiledNLP:
    """An NLP ``min f(x, p) s.t. g(x, p) <= 0, lbx <= x <= ubx`` as compiled CasADi functions, with the
    solvers built on it once (IPOPT cold and warm, CasADi's sqpmethod) and the exact derivatives used
    by the SQP back-end. Subclasses build the expressions and call :meth:`_compile`; :meth:`cached`
    loads them instead when an earlier process stored them (:mod:`.nlp_cache`)."""

    lazy_build_time = 0.0
    """Seconds spent building (or loading) the solvers and derivatives, each on its first use."""
    store: nlp_cache.Entry | None = None
    """Where this NLP's Functions are kept across processes (None: nowhere)."""
    EAGER = "graphs"
    """The cache bundle of the Functions built with the NLP (:attr:`functions`)."""

    @classmethod
    def cached(cls, structure) -> CompiledNLP:
        """The NLP of a structure loaded from the cache, else built (and stored there)."""
        store = nlp_cache.entry(structure, cls)
        nlp = cls._loaded(structure, store.load(cls.EAGER)) if store else None
        if nlp is None:
            nlp = cls(structure)
            if store:
                store.save(cls.EAGER, nlp.functions)
        nlp.store = store
        return nlp

    @classmethod
    def _loaded(cls, structure, functions: dict[str, ca.Function] | None) -> CompiledNLP | None:
        """The NLP from its stored Functions, without the Python graph build; None when some are missing."""
        if functions is None:
            return None
        nlp = cls.__new__(cls)
        nlp.structure = structure
        try:
            nlp._adopt(functions)
        except KeyError:
            return None
        return nlp

    def _compile(self, x, p, f, scale, g, regularisation=0.0, **functions: ca.Function) -> None:
        """Compile the expressions; ``functions``: a subclass's other Functions of (x, p, ...)."""
        # the solvers see f / scale, scale ~ the objective at the start: IPOPT's tolerances are
        # relative to the problem's scaling, and manoeuvres of a fraction of a degree have f ~ 1e-5;
        # a regularisation (of otherwise flat directions) is added to what the solvers see only
        seen = f / scale + regularisation
        self._adopt({"objective": ca.Function("f", [x, p], [f]),
                     "scaled_objective": ca.Function("f_scaled", [x, p], [seen]),
                     "constraints": ca.Function("g", [x, p], [g]),
                     "values": ca.Function("values", [x, p], [seen, g]),  # what the SQP's merit needs, in one call
                     **functions})
        self.expressions = Expressions(x, p, seen, g)

    def _adopt(self, functions: dict[str, ca.Function]) -> None:
        """Take the Functions built with the NLP (or loaded): subclasses take theirs too."""
        self.functions = functions
        self.objective, self.scaled_objective = functions["objective"], functions["scaled_objective"]
        self.constraints = functions["constraints"]
        self.n_constraints = int(self.constraints.numel_out(0))
        self.values = Buffered(functions["values"])

    @cached_property
    def expressions(self) -> Expressions:
        """The NLP's expressions as the solvers see them, which the lazy builds differentiate. A loaded
        NLP has its values Function only: called on fresh symbols it gives the same expressions (in C++,
        milliseconds; their derivatives are identical to those of the Python build)."""
        values = self.values.function
        x, p = ca.SX.sym("x", values.size_in(0)), ca.SX.sym("p", values.size_in(1))
        return Expressions(x, p, *values(x, p))

    def _artefact(self, name: str, build) -> ca.Function:
        """The Function ``name`` from the cache entry, else ``build()`` (and stored)."""
        loaded = self.store.load(name) if self.store else None
        if loaded is not None and name in loaded:
            return loaded[name]
        function = build()
        if self.store:
            self.store.save(name, {name: function})
        return function

    def unscaled(self, f_scaled: float, x: np.ndarray, p: np.ndarray) -> float:
        """The objective ``f`` from the value the solvers see (``f / scale`` plus the regularisation),
        without evaluating it again; ``inf`` for a failed solve's non-finite point (it has no objective)."""
        if not (math.isfinite(f_scaled) and np.all(np.isfinite(x))):
            return math.inf
        return float(f_scaled - self.regularisation(x)) * float(p[-1])

    def regularisation(self, x):
        """The regularisation added to what the solvers see (none here; numbers or CasADi)."""
        return 0.0

    @_built_lazily(buffered=True, stored=True)
    def derivatives(self) -> ca.Function:
        """``(x, p, λ) -> (f, ∇f, g, ∂g/∂x, ∇²L)`` for the SQP method (exact Hessian of the Lagrangian)."""
        e = self.expressions
        lam = ca.SX.sym("lam", e.g.numel())
        hess, _ = ca.hessian(e.f + ca.dot(lam, e.g), e.x)
        return self._derivative_function("derivatives", [lam], [hess])

    @_built_lazily(buffered=True, stored=True)
    def first_order(self) -> ca.Function:
        """``(x, p) -> (f, ∇f, g, ∂g/∂x)``: :attr:`derivatives` without the Hessian (a third of the cost)."""
        return self._derivative_function("first_order", [], [])

    def _derivative_function(self, name: str, inputs: list, outputs: list) -> ca.Function:
        e = self.expressions
        first = [e.f, ca.gradient(e.f, e.x), e.g, ca.jacobian(e.g, e.x)]
        # common subexpressions eliminated: a few seconds once per structure, 25-50% off every evaluation
        return ca.Function(name, [e.x, e.p, *inputs], first + outputs, {"cse": True})

    def ipopt(self, warm: bool, monotone: bool = False, options: SolverOptions = OWN_RULES) -> ca.Function:
        """IPOPT solver: cold, warm-started from previous multipliers, or cold with a small fixed
        barrier (the back-end's second try when the adaptive barrier runs out of iterations); built once
        per kind and ``options`` in this process.

        The solvers are rebuilt in every process, not stored (:mod:`.nlp_cache`): a serialized nlpsol
        holds its derivative graphs too, and loading the 2-UAV dynamic IPOPT (29 MB) took 1.9 s against
        1.3-1.5 s to build it from the expressions; sqpmethod 1.7 against 1.1 s."""
        kind = "ipopt_warm" if warm else "ipopt_monotone" if monotone else "ipopt"
        return self._solver(kind, options, lambda: self._make_ipopt(kind, options.over(IPOPT_DEFAULTS)))

    def _make_ipopt(self, kind: str, options: SolverOptions) -> ca.Function:
        # no bound relaxation (IPOPT's default 1e-8 lets g <= 0 end slightly positive: a separation
        # deficit); tight constraint tolerance, since optima sit exactly on D_min = d_min
        opts = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.tol": options.tol,
                "ipopt.constr_viol_tol": 1e-12, "ipopt.bound_relax_factor": 0.0,
                "ipopt.max_iter": options.max_iter, "ipopt.mu_strategy": "adaptive"}
        if kind == "ipopt_monotone":
            opts.update({"ipopt.mu_strategy": "monotone", "ipopt.mu_init": 1e-4})
        if kind == "ipopt_warm":  # (pushes of 1e-9 left a start at its own optimum, 1e-12 outside a constraint, no
            # room inside: IPOPT called the paper vehicles' Figure 7 re-plan infeasible; 1e-6 re-converges)
            opts.update({"ipopt.warm_start_init_point": "yes", "ipopt.warm_start_bound_push": 1e-6,
                         "ipopt.warm_start_mult_bound_push": 1e-6, "ipopt.mu_init": 1e-6})
        return ca.nlpsol(kind, "ipopt", self.expressions.nlpsol_problem(), opts)

    def sqpmethod(self, options: SolverOptions = OWN_RULES) -> Buffered:
        """CasADi's SQP with the active-set QP solver qrqp (quiet, tight tolerances), buffered: its inputs
        ``x0, p, lbx, ubx, lbg, ubg, lam_x0, lam_g0`` all given, in that order."""
        return self._solver("sqpmethod", options, lambda: Buffered(self._make_sqpmethod(options.over(SQPMETHOD_DEFAULTS))))

    def _make_sqpmethod(self, options: SolverOptions) -> ca.Function:
        quiet = {"print_iter": False, "print_header": False, "print_info": False, "error_on_fail": False}
        return ca.nlpsol("sqpmethod", "sqpmethod", self.expressions.nlpsol_problem(),
                         {"print_time": False, "qpsol": "qrqp", "qpsol_options": quiet, "print_iteration": False,
                          "print_header": False, "print_status": False, "tol_pr": 1e-12, "tol_du": options.tol,
                          "max_iter": options.max_iter, "error_on_fail": False})

    def _solver(self, kind: str, options: SolverOptions, build):
        """A solver built once per kind and options in this NLP (its build time counted in
        :attr:`lazy_build_time`)."""
        solvers = self.__dict__.setdefault("_solvers", {})
        if (kind, options) not in solvers:
            start = time.perf_counter()
            solvers[kind, options] = build()
            self.lazy_build_time += time.perf_counter() - start
        return solvers[kind, options]


class InstantaneousNLP(CompiledNLP):
    """The instantaneous manoeuvre (module docstring) as a compiled NLP."""

    def __init__(self, structure: Structure) -> None:
        """Build the expression graph (SX) of the objective and the pairwise constraints."""
        self.structure = structure
        n, rows = structure.n, structure.rows
        x = ca.SX.sym("x", structure.n_vars)
        p = ca.SX.sym("p", 4 * n + 2 * len(rows) + 1)
        k0, v0, wk, wv = (p[i * n:(i + 1) * n] for i in range(4))
        gamma, sign = p[4 * n:4 * n + len(rows)], p[4 * n + len(rows):4 * n + 2 * len(rows)]
        scale = p[-1]
        courses, speeds = self._motion(x, k0, v0)
        f = sum(wk[i] * (courses[i] - k0[i]) ** 2 + wv[i] * (speeds[i] - v0[i]) ** 2 for i in range(n))

        def own(i, q):
            return speeds[i] * ca.sin(courses[i] - gamma[q]) if i >= 0 else 0.0

        g = ca.vertcat(*[sign[q] * (own(a, q) - own(b, q)) for q, (a, b) in enumerate(rows)]) if rows \
            else ca.SX.zeros(0)
        self._compile(x, p, f, scale, g)

    def _motion(self, x, k0, v0):
        """Courses and speeds of all UAVs as expressions of the decision vector."""
        s, i_x = self.structure, 0
        courses, speeds = [], []
        for i in range(s.n):
            if s.turn[i]:
                courses.append(k0[i] + x[i_x])
                i_x += 1
            else:
                courses.append(k0[i])
        for i in range(s.n):
            if s.speed[i]:
                speeds.append(x[i_x])
                i_x += 1
            else:
                speeds.append(v0[i])
        return courses, speeds

    def decision(self, course_change: np.ndarray, speed: np.ndarray) -> np.ndarray:
        """Pack per-UAV course changes (rad) and speeds into the decision vector."""
        s = self.structure
        return np.concatenate([np.asarray(course_change)[list(s.turn)], np.asarray(speed)[list(s.speed)]])

    def unpack(self, x: np.ndarray, speed0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per-UAV course changes (rad) and speeds from the decision vector."""
        s = self.structure
        theta, speed = np.zeros(s.n), np.array(speed0, dtype=float)
        nt = sum(s.turn)
        theta[list(s.turn)] = x[:nt]
        speed[list(s.speed)] = x[nt:]
        return theta, speed

MAX_BUILT = 64
"""Structures whose NLPs one process keeps (least recently used dropped first): each holds its graphs and
up to three IPOPT instances, about 100 MB for two dynamic UAVs, so an unbounded store grew a long campaign's
workers past 11 GB. A dropped NLP is loaded again from the disk cache; only its solvers are rebuilt."""

_BUILT: OrderedDict[object, CompiledNLP] = OrderedDict()


def compiled(structure, build: type[CompiledNLP]) -> tuple[CompiledNLP, bool]:
    """The NLP of class ``build`` for a structure, built (or loaded from the cache across processes,
    :meth:`CompiledNLP.cached`) on first use in this process and kept among the :data:`MAX_BUILT` most
    recently used; ``(nlp, built_now)``."""
    if structure in _BUILT:
        _BUILT.move_to_end(structure)
        return _BUILT[structure], False
    nlp = _BUILT[structure] = build.cached(structure)
    while len(_BUILT) > MAX_BUILT:
        _BUILT.popitem(last=False)
    return nlp, True


def nlp_for(structure: Structure) -> tuple[InstantaneousNLP, bool]:
    """The compiled instantaneous NLP of a structure (see :func:`compiled`)."""
    return compiled(structure, InstantaneousNLP)
