"""Regularized-Stokeslet operators: dense assembly, blocked matrix-free matvec, linear solves.

The operator G maps point forces f (N, 3) exerted on the fluid to velocities at the same
points: mu u_i = sum_j S_eps(x_i - x_j) f_j (Cortez, Fauci & Medovikov 2005, Eq for H1, H2).
Flattened, G is 3N x 3N with index 3 i + a (point i, component a).

Each point may carry its own regularization eps_i (a coarse body next to a thin filament); the
pair uses eps_ij = sqrt((eps_i^2 + eps_j^2) / 2), which keeps G symmetric (the kernels depend
on eps only through eps^2) and reduces to eps_i on the diagonal.
"""

from __future__ import annotations

import functools

import equinox as eqx
import jax
import jax.numpy as jnp
import lineax as lx
import numpy as np

from .._validate import check_finite, check_range, check_shape, is_concrete
from ._kernels import stokeslet

__all__ = ["assemble", "matvec", "operator", "solve", "check_points", "pair_eps"]


def pair_eps(ei, ej):
    """Pair regularization sqrt((ei^2 + ej^2) / 2) (symmetric; equals ei when ei = ej)."""
    return jnp.sqrt(0.5 * (ei**2 + ej**2))


def _pair(xi, ei, xj, ej):
    return stokeslet(xi - xj, pair_eps(ei, ej))


def check_points(points, eps, *, name="points"):
    """Validate `points` (N, 3) finite and `eps` (scalar or (N,)) > 0; return eps as (N,).

    **Raises:** `ValueError` naming the argument, its value and the valid range.
    """
    check_shape(name, points, (None, 3))
    check_finite(name, points)
    check_range("eps", eps, unit="m")
    eps = jnp.asarray(eps, dtype=float)
    n = np.shape(points)[0]
    if eps.ndim == 0:
        eps = jnp.full((n,), eps)
    check_shape("eps", eps, (n,))
    return eps


@jax.jit
def _assemble(points, eps):
    # Outer map over targets i -> axis 0, inner over sources j -> axis 2 (the kernel's 3 x 3
    # sits on axes 1 and 3), so the (N, 3, N, 3) result is written in its final layout: no
    # transpose copy, no temporary larger than the matrix.
    inner = jax.vmap(_pair, in_axes=(None, None, 0, 0), out_axes=1)
    outer = jax.vmap(inner, in_axes=(0, 0, None, None), out_axes=0)
    n = points.shape[0]
    return outer(points, eps, points, eps).reshape(3 * n, 3 * n)


def assemble(points, eps):
    """Dense 3N x 3N regularized-Stokeslet matrix G with mu u = G f (jit-compiled).

    **Arguments:** `points` (N, 3) in m, `eps` (scalar or (N,), m > 0).

    **Returns:** G (3N, 3N), symmetric, in s^-1 m^-1 (divide by mu for velocities).
    Cortez, Fauci & Medovikov (2005). Differentiable in points and eps.
    """
    eps = check_points(points, eps)
    return _assemble(jnp.asarray(points, dtype=float), eps)


def _pad(points, eps, block):
    n = points.shape[0]
    m = -(-n // block) * block
    pad = m - n
    # Padded targets are far away copies of point 0: their rows are computed and dropped.
    pts = jnp.concatenate([points, jnp.broadcast_to(points[:1], (pad, 3))], axis=0)
    eps_p = jnp.concatenate([eps, jnp.broadcast_to(eps[:1], (pad,))], axis=0)
    return pts, eps_p, m


@functools.partial(jax.jit, static_argnames=("block",))
def _matvec(points, eps, forces, block):
    # Not the vmapped 3 x 3 pair kernel: per row block the Stokeslet's scalar factors H1, H2
    # (the formulas of `stokeslet`) are (B, N) arrays and the sums are matmuls,
    #   mu u_i = sum_j H1_ij f_j + x_i sum_j w_ij - sum_j w_ij x_j,  w_ij = H2_ij (x_i - x_j).f_j,
    # 3.5x faster on the CPU than contracting (B, N, 3, 3) kernel blocks, with temporaries of
    # a few (B, N) arrays. Points are centred first so the x_i sum_j w - sum_j w x_j split loses
    # no digits to a far origin. Checked against the dense matrix in tests/test_stokes.py.
    n = points.shape[0]
    points = points - jnp.mean(points, axis=0)
    tpts, teps, m = _pad(points, eps, block)
    tpts = tpts.reshape(m // block, block, 3)
    teps = teps.reshape(m // block, block)
    s = jnp.sum(points * forces, axis=1)
    e2j = eps**2
    c = 1.0 / (8.0 * jnp.pi)

    def one_block(args):
        xb, eb = args
        dx = xb[:, None, :] - points[None, :, :]
        r2 = jnp.sum(dx * dx, axis=-1)
        e2 = 0.5 * (eb[:, None] ** 2 + e2j[None, :])  # pair eps^2 (pair_eps rule)
        d = r2 + e2
        h2 = c / (d * jnp.sqrt(d))
        h1 = (r2 + 2 * e2) * h2
        w = h2 * (xb @ forces.T - s[None, :])
        return h1 @ forces + xb * jnp.sum(w, axis=1)[:, None] - w @ points

    u = jax.lax.map(one_block, (tpts, teps))
    return u.reshape(m, 3)[:n].reshape(-1)


def matvec(points, eps, forces, *, block=256):
    """Matrix-free product G f, row blocks of `block` target points under `lax.map`.

    **Arguments:** `points` (N, 3), `eps` (scalar or (N,)), `forces` (N, 3) or (3N,),
    `block` (static int; temporaries ~ 6 x 8 * block * N bytes).

    **Returns:** mu u flattened, (3N,). Equals `assemble(points, eps) @ forces.ravel()`.
    """
    eps = check_points(points, eps)
    n = np.shape(points)[0]
    f = jnp.asarray(forces, dtype=float).reshape(n, 3)
    return _matvec(jnp.asarray(points, dtype=float), eps, f, int(block))


def operator(points, eps, *, block=256):
    """The matrix-free G as a `lineax.FunctionLinearOperator` on vectors of shape (3N,).

    In SI units G ~ 1 / (8 pi eps) ~ 1e7 and point forces ~ 1e-15 N, magnitudes at which
    lineax's absolute breakdown checks in GMRES misfire; `solve(..., method="gmres")` therefore
    solves the nondimensional system (lengths in units of the mean eps, unit right-hand side).
    Use this operator for products, or rescale likewise before an iterative solve.
    """
    eps = check_points(points, eps)
    pts = jnp.asarray(points, dtype=float)
    n = pts.shape[0]
    fn = lambda f: _matvec(pts, eps, f.reshape(n, 3), int(block))  # noqa: E731
    return lx.FunctionLinearOperator(
        fn, jax.ShapeDtypeStruct((3 * n,), jnp.float64), tags=lx.symmetric_tag
    )


@functools.partial(jax.jit, static_argnames=("method", "block", "restart", "max_steps"))
def _solve(points, eps, rhs, method, rtol, block, restart, max_steps):
    n = points.shape[0]
    if method == "dense":
        g = _assemble(points, eps)
        # LU (LAPACK getrf): on the CPU jaxlib's getrf runs ~3x faster than its potrf, which
        # outweighs Cholesky's halved flop count (benchmarks/results_stokes.md).
        lu = jax.scipy.linalg.lu_factor(g)
        x = jax.scipy.linalg.lu_solve(lu, rhs)
        return eqx.error_if(
            x,
            ~jnp.all(jnp.isfinite(x)),
            "LU factorization of the Stokeslet matrix failed (singular): points too close "
            "for their eps",
        )
    # Work in units of the mean eps with O(1) right-hand sides: G(l x, l e) = G(x, e) / l, and
    # lineax's breakdown checks are absolute, so SI magnitudes (G ~ 1e7, f ~ 1e-15) break them.
    ell = jnp.mean(eps)
    p_nd, e_nd = points / ell, eps / ell
    fn = lambda f: _matvec(p_nd, e_nd, f.reshape(n, 3), block)  # noqa: E731
    op = lx.FunctionLinearOperator(fn, jax.ShapeDtypeStruct((3 * n,), jnp.float64))
    solver = lx.GMRES(rtol=rtol, atol=rtol, restart=restart, max_steps=max_steps)

    def one(b):
        scale = jnp.max(jnp.abs(b))
        scale = jnp.where(scale > 0, scale, 1.0)
        return lx.linear_solve(op, b / scale, solver, throw=True).value * (scale * ell)

    return jax.vmap(one, in_axes=1, out_axes=1)(rhs) if rhs.ndim == 2 else one(rhs)


def solve(points, eps, rhs, *, method="dense", rtol=1e-12, block=256, restart=60, max_steps=2000):
    """Solve G f = rhs for point forces (rhs = mu u, shape (3N,) or (3N, K)).

    **Arguments:** `points` (N, 3), `eps`, `rhs`, `method` ("dense": LU of the assembled
    matrix; "gmres": lineax GMRES on the blocked matrix-free operator), `rtol` (GMRES relative
    tolerance), `block`, `restart`, `max_steps` (GMRES; non-convergence raises).

    **Returns:** f with the shape of `rhs` (N).
    """
    if method not in ("dense", "gmres"):
        raise ValueError(f"method = {method!r} is invalid: it must be 'dense' or 'gmres'")
    eps = check_points(points, eps)
    rhs = jnp.asarray(rhs, dtype=float)
    n = np.shape(points)[0]
    if rhs.shape[0] != 3 * n:
        raise ValueError(f"rhs has shape {rhs.shape}; expected (3N,) or (3N, K) with N = {n}")
    if is_concrete(rtol):
        check_range("rtol", rtol, high=1.0)
    return _solve(
        jnp.asarray(points, dtype=float),
        eps,
        rhs,
        method,
        rtol,
        int(block),
        int(restart),
        int(max_steps),
    )
