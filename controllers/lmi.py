"""H2 state feedback and H2 norms by LMI (Yim & Park 2011, Eq. 13 and Eq. 32).

The state-feedback problem for ``x_dot = A x + B1 w + B2 u``, ``z = C x + D u``,
``u = -K x`` is::

    min trace(W) over X = X^T > 0, L, W
      A X + X A^T - B2 L - L^T B2^T + B1 B1^T < 0
      [[W, C X - D L], [(C X - D L)^T, X]] > 0
    K = L X^-1

With ``blocks`` the Lyapunov matrix X and L are block-diagonal (Eq. 30-32):
that is the SCSW-H2 relaxation. Solved with cvxpy, Clarabel first, SCS as
fallback.

Numerics (the reason for the scaling below): states, inputs and outputs of the
vehicle model differ by orders of magnitude (N m inputs against rad states),
and the closed-loop covariance under a single disturbance is nearly singular
(condition ~1e5), so K = L X^-1 from the raw problem is far from the Riccati
answer. The problem is solved in normalised coordinates ``x = T x~``,
``u = Tu u~``, ``z = tz z~``: Tu makes the columns of D unit-norm (an
unweighted input gets the geometric mean of the others), T is block-diagonal
with full blocks, from the Cholesky factor of the (regularised) closed-loop
covariance under an auxiliary Riccati gain, so X~ ~ I, and tz is the square
root of that gain's cost, so the optimum ~ 1. A block-diagonal T keeps the
block structure of X and L. Clarabel runs with tolerances 1e-10 (then its
defaults), SCS with 1e-7. Strict inequalities hold with the margin ``margin``
(in those units). With blocks, an output row that reads one block only goes
into that block's own small W-LMI (the same optimum, a smaller problem).
Every solve is checked afterwards: the gains must stabilise and their exact
cost (Lyapunov equation) must not exceed the LMI bound; otherwise DesignError.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

_REG = 1e-2  # regularisation of the correlation matrix behind T (bounds cond(T))
_FLOOR = 0.1  # smallest state scale, relative to the largest in its block
SOLVERS = ("clarabel", "scs")
"""Solvers tried, in order, by default."""


class DesignError(ValueError):
    """A controller design is impossible (infeasible) or its solve is not trustworthy."""


@dataclass(frozen=True)
class LmiResult:
    """The result of an H2 LMI solve.

    Attributes
    ----------
    K : numpy.ndarray
        (m0, n0) gain of the first block, ``u = -K x`` (``K = L0 X0^-1``).
    block_gains : tuple of numpy.ndarray
        ``L_i X_i^-1`` of every block (equal to ``(K,)`` without blocks).
    bound : float
        ``trace(W)`` at the optimum: the LMI's bound on the squared H2 norm
        (the quadratic cost) of the closed loop with ``block_gains``.
    X : numpy.ndarray
        The (block-diagonal) Lyapunov matrix in original units.
    solver : str
        Solver that produced the result ('clarabel' or 'scs').
    status : str
        The solver's status ('optimal').
    solve_time_s : float
        Wall time of the whole design (problem build + solve + checks), s.
    """

    K: np.ndarray
    block_gains: tuple
    bound: float
    X: np.ndarray
    solver: str
    status: str
    solve_time_s: float


def lyapunov_cost(A: np.ndarray, B: np.ndarray, C: np.ndarray) -> float:
    """Squared H2 norm ``trace(C P C^T)``, ``A P + P A^T + B B^T = 0``; inf if A is not Hurwitz."""
    if not np.all(np.isfinite(A)) or np.max(np.linalg.eigvals(A).real) >= 0:
        return float("inf")
    P = sla.solve_continuous_lyapunov(A, -B @ B.T)
    J = float(np.trace(C @ P @ C.T))
    return J if np.isfinite(J) and J >= 0 else float("inf")  # J < 0: lost accuracy


def lqr_gain(A, B1, B2, C, D):
    """H2-optimal (LQR) state-feedback gain and cost by Riccati, ``u = -K x``.

    ``Q = C^T C, R = D^T D, N = C^T D`` (scipy ``solve_continuous_are`` with
    ``s=N``); the cost is ``trace(B1^T P B1)``.

    Returns
    -------
    K : numpy.ndarray
    cost : float
    """
    Q, R, N = C.T @ C, D.T @ D, C.T @ D
    P = sla.solve_continuous_are(A, B2, Q, R, s=N)
    K = np.linalg.solve(R, B2.T @ P + N.T)
    return K, float(np.trace(B1.T @ P @ B1))


def _blockdiag_sizes(blocks, n, m):
    if blocks is None:
        return [(n, m)]
    blocks = [(int(a), int(b)) for a, b in blocks]
    if sum(a for a, _ in blocks) != n or sum(b for _, b in blocks) != m:
        raise DesignError(f"block sizes {blocks} do not add up to the system size ({n}, {m})")
    return blocks


def _scaling(A, B1, B2, C, D, blocks):
    """Block-diagonal state transformation, input and output scales (module docstring).

    Returns ``T`` (n, n), block-diagonal with full blocks, such that the
    closed-loop Gramian of an auxiliary Riccati gain is about the identity in
    ``x~ = T^-1 x``; ``tu`` (m,) input scales; ``tz`` the output scale.
    """
    n, m = B2.shape
    colnorm = np.linalg.norm(D, axis=0)
    live = colnorm > 0
    if m and not np.any(live):
        raise DesignError("the input weight D is zero: the H2 problem is singular")
    tu = np.ones(m)
    tu[live] = 1.0 / colnorm[live]
    # an unweighted input (the u_pi of SCSW, Eq. 26) is scaled like the weighted ones
    tu[~live] = np.exp(np.mean(np.log(tu[live]))) if m else 1.0
    B2s, Ds = B2 * tu, D * tu
    try:
        if m:
            # auxiliary Riccati gain, only to choose the scaling: unweighted inputs get a small weight
            Daux = np.vstack([Ds, np.diag((~live).astype(float))])
            Caux = np.vstack([C, np.zeros((m, n))])
            Kaux, _ = lqr_gain(A, B1, B2s, Caux, Daux)
            Acl, Ccl = A - B2s @ Kaux, Caux - Daux @ Kaux
        else:
            Acl, Ccl = A, C
        ok = np.max(np.linalg.eigvals(Acl).real) < 0
        P = sla.solve_continuous_lyapunov(Acl, -B1 @ B1.T) if ok else None
        ok = ok and np.all(np.isfinite(P)) and np.max(np.diag(P)) > 0
    except (np.linalg.LinAlgError, ValueError):
        ok = False
    if not ok:
        return np.eye(n), tu, 1.0
    P = (P + P.T) / 2
    d = np.sqrt(np.clip(np.diag(P), 0.0, None))
    T = np.zeros((n, n))
    i = 0
    for nb, _ in blocks:
        sl = slice(i, i + nb)
        db = d[sl]
        # a state the disturbance never reaches keeps a scale near its block's
        db = np.maximum(db, _FLOOR * max(db.max(), 1e-12 * d.max()))
        Pn = P[sl, sl] / db / db[:, None]
        T[sl, sl] = db[:, None] * np.linalg.cholesky(Pn + _REG * np.eye(nb))
        i += nb
    cost = float(np.trace(Ccl @ P @ Ccl.T))
    return T, tu, (np.sqrt(cost) if np.isfinite(cost) and cost > 0 else 1.0)


def _row_groups(C, D, blocks):
    """Rows of (C, D) grouped by the one block each touches, or None if a row couples blocks.

    With X, L block-diagonal and every output row reading one block only, the
    LMI ``[[W, C X - D L], [.., X]] > 0`` splits into one small LMI per block
    with the optimal W block-diagonal: the same optimum, a much smaller problem.
    """
    n_off = np.cumsum([0] + [nb for nb, _ in blocks])
    m_off = np.cumsum([0] + [mb for _, mb in blocks])
    groups = [[] for _ in blocks]
    for row in range(C.shape[0]):
        touched = [
            k
            for k in range(len(blocks))
            if np.any(C[row, n_off[k] : n_off[k + 1]]) or np.any(D[row, m_off[k] : m_off[k + 1]])
        ]
        if len(touched) > 1:
            return None
        if touched:
            groups[touched[0]].append(row)
    return groups


def _problem(A, B1, B2, C, D, blocks, margin):
    import cvxpy as cp

    n, m = B2.shape
    Xs = [cp.Variable((nb, nb), symmetric=True) for nb, _ in blocks]
    if m and any(mb == 0 for _, mb in blocks):
        raise DesignError("every block needs at least one input")
    Ls = [cp.Variable((mb, nb)) if mb else None for nb, mb in blocks]

    def bdiag(parts, sizes_r, sizes_c):
        if len(parts) == 1:
            return parts[0]
        return cp.bmat(
            [
                [part if i == j else np.zeros((sizes_r[i], sizes_c[j])) for j in range(len(parts))]
                for i, part in enumerate(parts)
            ]
        )

    nbs = [nb for nb, _ in blocks]
    mbs = [mb for _, mb in blocks]
    X = bdiag(Xs, nbs, nbs)
    cons = [Xi >> 1e-3 * margin * np.eye(Xi.shape[0]) for Xi in Xs]
    lyap = A @ X + X @ A.T + B1 @ B1.T
    if m:
        L = bdiag(Ls, mbs, nbs)
        lyap = lyap - B2 @ L - L.T @ B2.T
    lyap = (lyap + lyap.T) / 2
    cons.append(-lyap >> margin * np.eye(n))
    groups = _row_groups(C, D, blocks) if len(blocks) > 1 else None
    if groups is None:  # one W over all outputs
        parts = [(list(range(C.shape[0])), X, L if m else None, slice(0, n), slice(0, m))]
    else:
        n_off = np.cumsum([0] + nbs)
        m_off = np.cumsum([0] + mbs)
        parts = [
            (rows, Xs[k], Ls[k], slice(n_off[k], n_off[k + 1]), slice(m_off[k], m_off[k + 1]))
            for k, rows in enumerate(groups)
            if rows
        ]
    cost = 0
    for rows, Xk, Lk, cs, ms in parts:
        Ck, Dk = C[np.ix_(rows, range(C.shape[1]))][:, cs], D[rows][:, ms]
        CX = Ck @ Xk if Lk is None else Ck @ Xk - Dk @ Lk
        Wk = cp.Variable((len(rows), len(rows)), symmetric=True)
        big = cp.bmat([[Wk, CX], [CX.T, Xk]])
        cons.append((big + big.T) / 2 >> 0)
        cost = cost + cp.trace(Wk)
    prob = cp.Problem(cp.Minimize(cost), cons)
    return prob, Xs, Ls


def _solve(prob, solver):
    """Solve with one solver; Clarabel runs with tight tolerances, then its defaults."""
    import cvxpy as cp

    if solver == "clarabel":
        # in the normalised units Clarabel reaches 1e-10: K agrees with Riccati to ~1e-6
        prob.solve(
            solver=cp.CLARABEL,
            tol_gap_abs=1e-10,
            tol_gap_rel=1e-10,
            tol_feas=1e-10,
            tol_ktratio=1e-8,
        )
        if prob.status != cp.OPTIMAL:
            prob.solve(solver=cp.CLARABEL)
    elif solver == "scs":
        prob.solve(solver=cp.SCS, eps_abs=1e-7, eps_rel=1e-7, max_iters=50_000)
    else:
        raise DesignError(f"unknown LMI solver '{solver}' (choose from: {', '.join(SOLVERS)})")
    return prob.status


def h2_lmi(
    A: np.ndarray,
    B1: np.ndarray,
    B2: np.ndarray,
    C: np.ndarray,
    D: np.ndarray,
    *,
    blocks=None,
    solvers: tuple[str, ...] = SOLVERS,
    margin: float = 1e-7,
    rtol: float = 1e-4,
) -> LmiResult:
    """H2 state feedback by LMI (Eq. 13), optionally with block-diagonal X, L (Eq. 32).

    Parameters
    ----------
    A, B1, B2, C, D : numpy.ndarray
        ``x_dot = A x + B1 w + B2 u``, ``z = C x + D u``.
    blocks : sequence of (int, int), optional
        State and input sizes of the diagonal blocks of X and L; default one block.
    solvers : tuple of str
        Solvers to try in order ('clarabel', 'scs').
    margin : float
        Margin of the strict inequalities, in the normalised units (module docstring).
    rtol : float
        Relative tolerance of the check that the exact cost of the gains is
        within the LMI bound.

    Returns
    -------
    LmiResult

    Raises
    ------
    DesignError
        Infeasible problem, or no solver returned a gain that passes the check.
    """
    import cvxpy as cp  # here, not at the top: a cached design never pays its import

    t0 = time.perf_counter()
    A, B1, B2, C, D = (np.atleast_2d(np.asarray(M, float)) for M in (A, B1, B2, C, D))
    n, m = B2.shape
    blocks = _blockdiag_sizes(blocks, n, m)
    for name, M in (("A", A), ("B1", B1), ("B2", B2), ("C", C), ("D", D)):
        if not np.all(np.isfinite(M)):
            raise DesignError(f"H2 LMI: matrix {name} is not finite")
    T, tu, tz = _scaling(A, B1, B2, C, D, blocks)
    Ti = np.linalg.inv(T)
    As = Ti @ A @ T
    B1s = Ti @ B1
    B2s = Ti @ B2 * tu
    Cs = C @ T / tz
    Ds = D * tu / tz
    failures = []
    for solver in solvers:
        prob, Xs, Ls = _problem(As, B1s, B2s, Cs, Ds, blocks, margin)
        try:
            with warnings.catch_warnings():
                # an inaccurate solve is reported by its status, checked below
                warnings.filterwarnings("ignore", message="Solution may be inaccurate")
                status = _solve(prob, solver)
        except cp.error.SolverError as exc:
            failures.append(f"{solver}: {exc}".splitlines()[0])
            continue
        if status != cp.OPTIMAL:
            failures.append(f"{solver}: {status}")
            continue
        gains, Xo = [], []
        i = j = 0
        for (nb, mb), Xv, Lv in zip(blocks, Xs, Ls, strict=True):
            Tb = T[i : i + nb, i : i + nb]
            Xi = Tb @ Xv.value @ Tb.T
            Xo.append(Xi)
            if mb:
                Li = tu[j : j + mb, None] * Lv.value @ Tb.T
                gains.append(np.linalg.solve(Xi.T, Li.T).T)
            i, j = i + nb, j + mb
        bound = float(prob.value) * tz**2
        G = sla.block_diag(*gains) if m else np.zeros((0, n))
        exact = lyapunov_cost(A - B2 @ G, B1, C - D @ G)
        if not np.isfinite(exact) or exact > bound * (1 + rtol):
            failures.append(
                f"{solver}: gain fails the check (exact cost {exact:.6g} vs LMI bound {bound:.6g})"
            )
            continue
        return LmiResult(
            K=gains[0] if gains else np.zeros((0, n)),
            block_gains=tuple(gains),
            bound=bound,
            X=sla.block_diag(*Xo),
            solver=solver,
            status=status,
            solve_time_s=time.perf_counter() - t0,
        )
    raise DesignError("H2 LMI has no trustworthy solution (" + "; ".join(failures) + ")")


def h2_norm_lmi(A: np.ndarray, B: np.ndarray, C: np.ndarray, **kw) -> float:
    """H2 norm of ``(A, B, C, 0)`` from the same LMI code (no input: ``B2`` empty).

    Returns
    -------
    float
        ``sqrt(min trace(W))`` subject to ``A X + X A^T + B B^T < 0`` and
        ``[[W, C X], [X C^T, X]] > 0``.

    Raises
    ------
    DesignError
        A not Hurwitz (the norm is infinite) or the solve fails.
    """
    A = np.atleast_2d(np.asarray(A, float))
    if np.max(np.linalg.eigvals(A).real) >= 0:
        raise DesignError("H2 norm: A is not Hurwitz, the norm is infinite")
    B = np.asarray(B, float).reshape(A.shape[0], -1)
    C = np.asarray(C, float).reshape(-1, A.shape[0])
    n = A.shape[0]
    res = h2_lmi(A, B, np.zeros((n, 0)), C, np.zeros((C.shape[0], 0)), **kw)
    return float(np.sqrt(res.bound))
