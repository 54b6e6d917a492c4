"""Krylov iterations for the Floquet analysis: Arnoldi (CGS2), GMRES on its basis, and inexact
Newton on GMRES.

Host loops (NumPy) around a matrix-vector product that is one compiled JVP of the return map
(a whole revolution), so every Krylov iteration reuses that one program. GMRES checks its
least-squares residual after every step and stops at the first product that reaches the
tolerance (a restarted GMRES would run whole cycles). Reference: Saad, *Iterative Methods
for Sparse Linear Systems* (2003), Algorithms 6.1 (Arnoldi) and 6.9 (GMRES).
"""

from __future__ import annotations

import numpy as np

__all__ = ["arnoldi", "gmres", "newton_krylov"]


def arnoldi(matvec, v0, m, stop=None):
    """Up to `m` steps of Arnoldi on `matvec` from v0, classical Gram-Schmidt twice (CGS2).

    A host loop (NumPy) around `matvec`, so one compiled JVP of P serves every Krylov
    iteration. Stops early at breakdown (an invariant subspace: |w| <= 1e-13 |A q_j|) or when
    `stop(h, j)` is true after column j. **Returns:** (q (k+1, n) orthonormal rows, h (k+1, k)
    upper Hessenberg with A q[:k]^T = q^T h, k the steps taken (= matvecs), breakdown).
    """
    v0 = np.asarray(v0, float)
    q = np.zeros((m + 1, v0.size))
    h = np.zeros((m + 1, m))
    q[0] = v0 / np.linalg.norm(v0)
    for j in range(m):
        w = np.asarray(matvec(q[j]), float)
        w_norm = np.linalg.norm(w)
        for _ in range(2):  # CGS2: the second pass restores orthogonality to round-off
            c = q[: j + 1] @ w
            w = w - c @ q[: j + 1]
            h[: j + 1, j] += c
        beta = np.linalg.norm(w)
        h[j + 1, j] = beta
        if beta <= 1e-13 * w_norm:
            return q[: j + 1], h[: j + 1, : j + 1], j + 1, True
        q[j + 1] = w / beta
        if stop is not None and stop(h[: j + 2, : j + 1], j):
            return q[: j + 2], h[: j + 2, : j + 1], j + 1, False
    return q, h, m, False


def gmres(matvec, b, m, rtol):
    """min |b - A x| over the Krylov space of A and b (x0 = 0, no restart, at most m steps),
    stopping at the first step whose least-squares residual is <= rtol |b|. **Returns:**
    (x, matvecs, relative residual)."""
    b = np.asarray(b, float)
    beta = np.linalg.norm(b)

    def lsq(h):
        e1 = np.zeros(h.shape[0])
        e1[0] = beta
        y = np.linalg.lstsq(h, e1, rcond=None)[0]
        return y, np.linalg.norm(e1 - h @ y)

    q, h, k, _ = arnoldi(matvec, b, m, lambda h, j: lsq(h)[1] <= rtol * beta)
    y, res = lsq(h)
    return q[: y.size].T @ y, k, res / beta


def newton_krylov(evaluate, linearize, u, tol, max_newton, krylov_dim, gmres_rtol):
    """Inexact Newton on F(u) = 0, each step's F'(u) du = -F(u) by `gmres` to relative
    residual `gmres_rtol`.

    **Arguments:** `evaluate(u) -> (F(u), extra)`; `linearize(u) -> (d -> F'(u) d)`; `u`
    (start); `tol` (stop at |F| <= tol); `max_newton`; `krylov_dim` (most GMRES steps per
    Newton step); `gmres_rtol`. Stops also when a step no longer reduces |F| (0.9x).
    **Returns:** (u, |F(u)|, Newton steps, products, extra at u); F is evaluated once more
    than the Newton steps.
    """
    r, extra = evaluate(u)
    res, prev = float(np.linalg.norm(r)), np.inf
    it = products = 0
    while res > tol and it < max_newton and res < 0.9 * prev and np.isfinite(res):
        du, k, _ = gmres(linearize(u), -r, krylov_dim, gmres_rtol)
        u = u + du
        r, extra = evaluate(u)
        prev, res = res, float(np.linalg.norm(r))
        it, products = it + 1, products + k
    return u, res, it, products, extra
