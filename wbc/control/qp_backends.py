r"""QP backends behind one small interface: ProxQP (default) and DAQP.

A backend solves the dense problem

.. math::

    \min_x \tfrac12 x^T H x + g^T x \quad \text{s.t.}\quad A x = b,\;
    l \le C x \le u,\; l_{box} \le x \le u_{box}

held in a preallocated :class:`QpProblem` (``BIG`` = 1e20 stands for
infinity). The task-space QP fills the problem in place each tick and calls
``backend.solve(problem)`` (or ``solve_finite`` once the problem is known
finite); a backend keeps its solver alive across ticks
and warm-starts it.

Backends (:data:`BACKENDS`): ``"proxqp"``, ProxQP's dense solver in the
compiled core; ``"daqp_core"``, DAQP in the compiled core
(``src/daqp_solver.cpp``), reading the bound problem without a copy
through Python; ``"daqp"``, the same solver through the ``daqp`` Python
package (kept for comparison). The finiteness check and the solution check
of a problem are the core's (``src/qp_check.hpp``), the ones the core's
assembly uses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from ..exceptions import InvalidConfig, QpInfeasible
from . import _assembly as core
from .settings import PROXQP_EPS_PRIMAL_INF, QP_BACKENDS

BIG = 1e20
#: Status of a problem refused before solving (non-finite data).
STATUS_NON_FINITE = -3
#: ProxQP inner iterations per outer iteration at most (its default,
#: 1500, lets a degenerate problem run 300,000 iterations in one tick).
MAX_ITER_IN = 100
#: DAQP's iteration limit (one iteration adds or removes one constraint of
#: the working set; the walking QP takes 1-7 from the equalities alone,
#: 1-2 warm-started).
DAQP_ITER_LIMIT = 1000


@dataclass
class QpProblem:
    """A dense QP, arrays written in place by the task-space QP.

    Attributes:
        H: Hessian. Shape (n, n).
        g: Gradient. Shape (n,).
        A: Equality matrix. Shape (n_eq, n).
        b: Equality right-hand side. Shape (n_eq,).
        C: Inequality matrix. Shape (n_in, n).
        l: Inequality lower bounds. Shape (n_in,).
        u: Inequality upper bounds. Shape (n_in,).
        l_box: Lower bounds on x. Shape (n,).
        u_box: Upper bounds on x. Shape (n,).
    """

    H: np.ndarray
    g: np.ndarray
    A: np.ndarray
    b: np.ndarray
    C: np.ndarray
    l: np.ndarray  # noqa: E741 (the usual name of the lower bound)
    u: np.ndarray
    l_box: np.ndarray
    u_box: np.ndarray
    # the stacked rows [A; C; I] and bounds [b; l; l_box], [b; u; u_box]
    # the arrays above are views of (set by zeros())
    _rows: np.ndarray = field(init=False, repr=False, compare=False)
    _lo: np.ndarray = field(init=False, repr=False, compare=False)
    _hi: np.ndarray = field(init=False, repr=False, compare=False)

    @classmethod
    def zeros(cls, n: int, n_eq: int, n_in: int) -> "QpProblem":
        """All-zero matrices and unbounded boxes of the given sizes.

        The rows of ``A`` and ``C`` are views of one stacked matrix
        (followed by an identity), and the bounds views of two stacked
        vectors.

        Args:
            n: Number of variables.
            n_eq: Number of equality rows.
            n_in: Number of two-sided inequality rows.
        """
        rows = np.zeros((n_eq + n_in + n, n))
        rows[n_eq + n_in:] = np.eye(n)
        lo = np.zeros(n_eq + n_in + n)
        hi = np.zeros(n_eq + n_in + n)
        lo[n_eq + n_in:], hi[n_eq + n_in:] = -BIG, BIG
        prob = cls(H=np.zeros((n, n)), g=np.zeros(n), A=rows[:n_eq],
                   b=lo[:n_eq], C=rows[n_eq:n_eq + n_in],
                   l=lo[n_eq:n_eq + n_in], u=hi[n_eq:n_eq + n_in],
                   l_box=lo[n_eq + n_in:], u_box=hi[n_eq + n_in:])
        prob._rows, prob._lo, prob._hi = rows, lo, hi
        return prob

    @property
    def sizes(self) -> tuple[int, int, int]:
        """``(n, n_eq, n_in)``."""
        return self.H.shape[0], self.A.shape[0], self.C.shape[0]

    def check_finite(self) -> None:
        """Refuse a problem with a NaN or infinite target, at once.

        The matrices come from the (checked) state; the targets enter the
        gradient and the equality right-hand side, and the bounds: the
        core's check (``BIG`` bounds are finite).

        Raises:
            QpInfeasible: Non-finite ``g``, ``b``, ``l``, ``u`` or a bound
                (status :data:`STATUS_NON_FINITE`), before any solver runs.
        """
        if core.qp_finite(self.g, self.b, self.l, self.u, self.l_box,
                          self.u_box):
            return
        bad = [k for k in ("g", "b", "l", "u", "l_box", "u_box")
               if not np.all(np.isfinite(getattr(self, k)))]
        raise QpInfeasible(
            f"Expected a finite QP, got NaN or inf in {bad} (a non-finite "
            f"task target or bound)", status=STATUS_NON_FINITE)

    def violation(self, x: np.ndarray) -> float:
        """Largest violation of the constraints by ``x``.

        The equality residual ``|A x - b|`` and the excesses of ``C x``
        over ``[l, u]`` and of ``x`` over ``[l_box, u_box]``, in the rows'
        own units (the core's check; +inf for a non-finite ``x``);
        :meth:`worst_block` names the block.
        """
        return self.check(x)[0]

    def worst_block(self, x: np.ndarray) -> str:
        """Name of the most violated block.

        ``"equality rows"``, ``"inequality rows"``, ``"bounds"`` or
        ``"none"``.
        """
        return self.check(x)[1]

    def check(self, x: np.ndarray) -> tuple[float, str]:
        """:meth:`violation` and :meth:`worst_block` in one core call."""
        return core.qp_violation(self.A, self.b, self.C, self.l, self.u,
                                 self.l_box, self.u_box, x)

    def as_dict(self) -> dict[str, np.ndarray]:
        """Copies of the arrays: ``H, g, A, b, C, l, u, l_box, u_box``."""
        return {k: getattr(self, k).copy() for k in
                ("H", "g", "A", "b", "C", "l", "u", "l_box", "u_box")}


@dataclass
class QpResult:
    """What a backend returns.

    Attributes:
        x: Primal solution. Shape (n,). May be a view of the solver's
            memory: valid until the next solve.
        status: 0 when solved.
        iterations: Solver iterations.
    """

    x: np.ndarray
    status: int
    iterations: int


class QpBackend(Protocol):
    """A QP solver kept alive across ticks.

    Attributes:
        name: Backend name (``"proxqp"``, ``"daqp"``).
        cold_restarts: Solves retried from scratch after a failure.
    """

    name: str

    @property
    def cold_restarts(self) -> int:
        """Solves retried from scratch after a failure."""
        ...

    def solve(self, problem: QpProblem) -> QpResult:
        """Solve ``problem``, warm-started from the previous solution.

        Raises:
            QpInfeasible: The solver found no solution.
        """
        ...

    def solve_finite(self, problem: QpProblem) -> QpResult:
        """:meth:`solve` of a problem already checked finite."""
        ...


class ProxQpBackend:
    """One dense ProxQP kept alive, the compiled core's ``ProxQp``.

    ``init`` on the first solve, then ``update()`` and a solve warm-started
    from the previous result each tick. A warm start from a far-away
    previous solution (contact switch) can make ProxQP report a false
    infeasibility: the solve is then retried once from scratch,
    preconditioner recomputed, and counted in :attr:`cold_restarts`.

    The solver is ProxQP's dense one built into the core
    (``src/proxqp.cpp``), not the proxsuite wheel's module: the wheel's
    AVX kernels round differently with the address of the factor's
    storage, which proxsuite 0.8 aligns to 16 bytes only, so the same
    problem gave different solutions from one walk to the next in a
    process.

    Args:
        n: Number of variables.
        n_eq: Number of equality rows.
        n_in: Number of inequality rows.
        eps_abs: Absolute tolerance of ProxQP.
        max_iter: Iteration limit of ProxQP.
        eps_primal_inf: ProxQP's primal infeasibility tolerance.
    """

    name = "proxqp"

    def __init__(self, n: int, n_eq: int, n_in: int, *, eps_abs: float,
                 max_iter: int,
                 eps_primal_inf: float = PROXQP_EPS_PRIMAL_INF):
        self.qp = core.ProxQp(n, n_eq, n_in, eps_abs, max_iter, MAX_ITER_IN,
                              eps_primal_inf)
        self._initialized = False
        self.cold_restarts = 0

    def _cold_solve(self, p: QpProblem, initial_guess: str | None = None
                    ) -> None:
        """``init`` (new preconditioner) and solve without warm start.

        Args:
            p: The problem.
            initial_guess: ProxQP initial guess of this solve (``"none"``);
                None keeps ProxQP's default (equality constrained). Warm
                starting is switched on only afterwards, once a previous
                result exists (setting it before the first solve crashes
                proxsuite 0.8).
        """
        if initial_guess is not None:
            self.qp.set_initial_guess(initial_guess)
        self.qp.init(p.H, p.g, p.A, p.b, p.C, p.l, p.u, p.l_box, p.u_box)
        self.qp.solve()
        self.qp.set_initial_guess("previous_result")

    def solve(self, problem: QpProblem) -> QpResult:
        """See :class:`QpBackend`."""
        problem.check_finite()
        return self.solve_finite(problem)

    def solve_finite(self, problem: QpProblem) -> QpResult:
        """:meth:`solve` of a problem already checked finite."""
        p = problem
        if not self._initialized:
            self._cold_solve(p)
            self._initialized = True
        else:
            self.qp.update(p.H, p.g, p.A, p.b, p.C, p.l, p.u, p.l_box,
                           p.u_box)
            self.qp.solve()
        qp = self.qp
        status = qp.status
        if status != 0:
            self.cold_restarts += 1
            self._cold_solve(p, "none")
            status = qp.status
        x = qp.x
        if status != 0 or not math.isfinite(x.sum()):
            raise QpInfeasible(
                f"ProxQP failed with status {qp.status_name} after "
                f"{qp.iterations} iterations (primal residual "
                f"{qp.primal_residual:.2e}, dual {qp.dual_residual:.2e})",
                status=status)
        return QpResult(x=x, status=status, iterations=qp.iterations)


class DaqpBackend:
    """The same problem with DAQP, warm-started from the last solution.

    Constraint stack: simple bounds on x, then the equalities (sense 5)
    and the two-sided rows of C; 1e20 stands for infinity.

    Args:
        n: Number of variables.
        n_eq: Number of equality rows.
        n_in: Number of inequality rows.

    Raises:
        InvalidConfig: daqp is not installed.
    """

    name = "daqp"

    def __init__(self, n: int, n_eq: int, n_in: int):
        try:
            import daqp
        except ImportError:
            raise InvalidConfig(
                "QP backend 'daqp' needs the daqp package: pip install "
                "daqp (or pip install -e '.[bench]')") from None
        self._daqp = daqp
        self.cold_restarts = 0
        self._A = np.zeros((n_eq + n_in, n))
        self._up = np.zeros(n + n_eq + n_in)
        self._lo = np.zeros(n + n_eq + n_in)
        self._sense = np.zeros(n + n_eq + n_in, dtype=np.int32)
        self._sense[n:n + n_eq] = 5
        self._x: np.ndarray | None = None

    def solve(self, problem: QpProblem) -> QpResult:
        """See :class:`QpBackend`."""
        problem.check_finite()
        return self.solve_finite(problem)

    def solve_finite(self, problem: QpProblem) -> QpResult:
        """:meth:`solve` of a problem already checked finite."""
        p = problem
        n, ne, _ = p.sizes
        Ad, up, lo = self._A, self._up, self._lo
        Ad[:ne] = p.A
        Ad[ne:] = p.C
        up[:n], lo[:n] = p.u_box, p.l_box
        up[n:n + ne] = p.b
        lo[n:n + ne] = p.b
        up[n + ne:], lo[n + ne:] = p.u, p.l
        kw = {} if self._x is None else {"primal_start": self._x}
        # daqp reads raw C-ordered buffers: no strided views
        H, g = np.ascontiguousarray(p.H), np.ascontiguousarray(p.g)
        x, _, exitflag, info = self._daqp.solve(H, g, Ad, up, lo,
                                                self._sense, **kw)
        if exitflag != 1 or not math.isfinite(float(np.sum(x))):
            self._x = None
            raise QpInfeasible(
                f"DAQP failed with exit flag {exitflag}",
                status=-exitflag if exitflag != 1 else -1)
        self._x = x
        return QpResult(x=x, status=0,
                        iterations=int(info.get("iterations", -1)))


class DaqpCoreBackend:
    """DAQP compiled into the core (``src/daqp_solver.cpp``).

    The solver reads the arrays of the problem it is bound to (bound on
    the first solve of a problem): a solve is one call, which copies the
    problem into DAQP's layout, forms its LDP and starts from the working
    set the previous solve ended with (the first solve, and one retried
    after a failure, counted in :attr:`cold_restarts`, start from the
    equalities alone).

    Args:
        n: Number of variables.
        n_eq: Number of equality rows.
        n_in: Number of inequality rows.
        eps_abs: DAQP's primal tolerance, in the rows' units.
    """

    name = "daqp_core"

    def __init__(self, n: int, n_eq: int, n_in: int, *, eps_abs: float):
        self.qp = core.Daqp(n, n_eq, n_in, eps_abs, DAQP_ITER_LIMIT)
        self._bound: QpProblem | None = None

    @property
    def cold_restarts(self) -> int:
        """Solves retried from scratch after a failure."""
        return self.qp.cold_restarts

    def solve(self, problem: QpProblem) -> QpResult:
        """See :class:`QpBackend`."""
        problem.check_finite()
        return self.solve_finite(problem)

    def solve_finite(self, problem: QpProblem) -> QpResult:
        """:meth:`solve` of a problem already checked finite."""
        qp = self.qp
        if problem is not self._bound:
            p = problem
            qp.bind(p.H, p.g, p.A, p.b, p.C, p.l, p.u, p.l_box, p.u_box)
            self._bound = problem
        if qp.solve() != 1:
            raise QpInfeasible(
                f"DAQP failed with exit flag {qp.exitflag} "
                f"({qp.status_name}) after {qp.iterations} iterations",
                status=qp.exitflag)
        return QpResult(x=qp.x, status=0, iterations=qp.iterations)


#: The backends' names (the choices of ``qp_backend``).
BACKENDS = QP_BACKENDS



def make_backend(name: str, n: int, n_eq: int, n_in: int, *,
                 eps_abs: float, max_iter: int,
                 eps_primal_inf: float = PROXQP_EPS_PRIMAL_INF) -> QpBackend:
    """The backend called ``name`` for a problem of the given sizes.

    Args:
        name: One of :data:`BACKENDS`.
        n: Number of variables.
        n_eq: Number of equality rows.
        n_in: Number of inequality rows.
        eps_abs: Absolute tolerance (ProxQP's; DAQP core's primal one).
        max_iter: Iteration limit (ProxQP).
        eps_primal_inf: Primal infeasibility tolerance (ProxQP).

    Raises:
        InvalidConfig: Unknown name, or its package is missing.
    """
    if name == "proxqp":
        return ProxQpBackend(n, n_eq, n_in, eps_abs=eps_abs,
                             max_iter=max_iter, eps_primal_inf=eps_primal_inf)
    if name == "daqp_core":
        return DaqpCoreBackend(n, n_eq, n_in, eps_abs=eps_abs)
    if name == "daqp":
        return DaqpBackend(n, n_eq, n_in)
    raise InvalidConfig(
        f"Unknown QP backend '{name}': expected one of {list(BACKENDS)}")
