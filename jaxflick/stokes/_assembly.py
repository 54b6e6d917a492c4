"""Regularized-Stokeslet operators: dense assembly, blocked matrix-free matvec, linear solves.

The operator G maps point forces f (N, 3) exerted on the fluid to velocities at the same
points: mu u_i = sum_j S_eps(x_i - x_j) f_j (Cortez, Fauci & Medovikov 2005, Eq for H1, H2).
Flattened, G is 3N x 3N with index 3 i + a (point i, component a).

Each point may carry its own regularization eps_i (a coarse body next to a thin filament); the
pair uses eps_ij = sqrt((eps_i^2 + eps_j^2) / 2), which keeps G symmetric (the kernels depend
on eps only through eps^2) and reduces to eps_i on the diagonal.
"""

from __future__ import annotations

import contextlib
import functools
import time
import warnings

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
    if method == "refined":
        raise TypeError(
            "method='refined' is a host-side (numpy/scipy) solve and cannot be traced "
            "(jit/grad/vmap): call stokes.solve(..., method='refined') with concrete arrays"
        )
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


# ----------------------------------------------------------------------------- refined
# Mixed precision for systems too large for the float64 LU: G is assembled in float32 row
# blocks into one preallocated array, factorized in place (Cholesky, G being SPD for the
# Cortez blob; LU if float32 Cholesky fails), and the float32 solution is refined with
# float64 residuals from the blocked matrix-free `_matvec`.

_REFINED_BLOCK_BYTES = 2**28  # float64 temporaries of one assembly row block


@jax.jit
def _assemble_rows32(xb, eb, points, eps):
    # Rows of the target points xb (B, 3) against all sources, laid out as in `_assemble`:
    # (3B, 3N), computed in float64 by the pair kernel and stored as float32.
    inner = jax.vmap(_pair, in_axes=(None, None, 0, 0), out_axes=1)
    outer = jax.vmap(inner, in_axes=(0, 0, None, None), out_axes=0)
    blk = outer(xb, eb, points, eps).reshape(3 * xb.shape[0], 3 * points.shape[0])
    return blk.astype(jnp.float32)


def _fill32(out, points, eps):
    """Write G(points, eps) into the C-ordered float32 array `out` (3N, 3N), row block by
    row block (no other full-size array is made)."""
    n = points.shape[0]
    block = int(max(1, min(n, _REFINED_BLOCK_BYTES // (72 * n))))
    pts, eps_p, _ = _pad(points, eps, block)
    for i0 in range(0, n, block):
        i1 = min(i0 + block, n)
        blk = _assemble_rows32(pts[i0 : i0 + block], eps_p[i0 : i0 + block], points, eps)
        out[3 * i0 : 3 * i1] = np.asarray(blk)[: 3 * (i1 - i0)]
    return out


# scipy's bundled OpenBLAS (0.3.30; numpy's 0.3.31 too) crashed here (SIGSEGV in
# sgemm_oncopy under its threaded potrf) factorizing a 26.8k x 26.8k float32 matrix, while
# 24k and the single-threaded path were fine: factorizations of matrices over 2^31 bytes
# run with one OpenBLAS thread.
_SINGLE_THREAD_BYTES = 2**31


@functools.cache
def _openblas_thread_controls():
    """(get, set) pairs of the OpenBLAS libraries loaded in this process (Linux; else none)."""
    import ctypes

    try:
        with open("/proc/self/maps") as fh:
            paths = {ln.split()[-1] for ln in fh if "openblas" in ln.lower() and "/" in ln}
    except OSError:
        return ()
    out = []
    for path in sorted(p for p in paths if p.startswith("/")):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for get_name, set_name in (
            ("scipy_openblas_get_num_threads", "scipy_openblas_set_num_threads"),
            ("scipy_openblas_get_num_threads64_", "scipy_openblas_set_num_threads64_"),
            ("openblas_get_num_threads", "openblas_set_num_threads"),
        ):
            get, set_ = getattr(lib, get_name, None), getattr(lib, set_name, None)
            if get is not None and set_ is not None:
                get.restype, set_.argtypes = ctypes.c_int, [ctypes.c_int]
                out.append((get, set_))
                break
    return tuple(out)


@contextlib.contextmanager
def _blas_threads(n_threads):
    """Run the block with `n_threads` OpenBLAS threads (None: unchanged); yields the count."""
    controls = _openblas_thread_controls() if n_threads is not None else ()
    old = [get() for get, _ in controls]
    for _, set_ in controls:
        set_(n_threads)
    try:
        yield n_threads if controls else None
    finally:
        for (_, set_), k in zip(controls, old):
            set_(k)


def _factorize32(g, refill):
    """Factorize the symmetric float32 matrix `g` (C-ordered) in place.

    Cholesky first; its transpose is a Fortran-ordered view of the same symmetric matrix, so
    LAPACK works on `g`'s memory without a copy. If float32 Cholesky finds the matrix not
    positive definite (its memory is then partly overwritten), `refill(g)` writes the matrix
    again and float32 LU factorizes it, with a warning. Returns (solve32, name, threads):
    threads is 1 where OpenBLAS was limited to one thread (matrices over 2^31 bytes).
    """
    import scipy.linalg

    threads = 1 if g.nbytes >= _SINGLE_THREAD_BYTES else None
    a = g.T
    try:
        with _blas_threads(threads) as used:
            c = scipy.linalg.cho_factor(a, lower=False, overwrite_a=True, check_finite=False)
        if not np.may_share_memory(c[0], g):
            raise RuntimeError("cho_factor copied the matrix; expected an in-place factorization")

        def solve32(b):
            with _blas_threads(threads):
                return scipy.linalg.cho_solve(c, b, check_finite=False)

        return solve32, "cholesky", used
    except np.linalg.LinAlgError as err:
        warnings.warn(
            f"float32 Cholesky of the Stokeslet matrix failed ({err}); using float32 LU",
            RuntimeWarning,
            stacklevel=3,
        )
    refill(g)
    with _blas_threads(threads) as used:
        lu = scipy.linalg.lu_factor(a, overwrite_a=True, check_finite=False)

    def solve32(b):
        with _blas_threads(threads):
            return scipy.linalg.lu_solve(lu, b, check_finite=False)

    return solve32, "lu", used


@functools.partial(jax.jit, static_argnames=("block",))
def _matvec_columns(points, eps, x, block):
    # x (3N, K): the float64 blocked product column by column (vmap keeps the (B, N) kernel
    # factors unbatched, so they are computed once per block for all K columns).
    n = points.shape[0]
    one = lambda f: _matvec(points, eps, f.reshape(n, 3), block)  # noqa: E731
    return jax.vmap(one, in_axes=1, out_axes=1)(x)


def _solve_refined(points, eps, rhs, rtol, block, max_iter=30):
    t0 = time.perf_counter()
    points = np.asarray(points, dtype=np.float64)
    eps = np.asarray(eps, dtype=np.float64)
    b = np.asarray(rhs, dtype=np.float64)
    vec = b.ndim == 1
    b = b.reshape(b.shape[0], -1)
    # Units of the mean eps: G(x / l, e / l) = l G(x, e); unit-sized right-hand sides.
    ell = float(np.mean(eps))
    p_nd = jnp.asarray(points / ell)
    e_nd = jnp.asarray(eps / ell)
    scale = np.max(np.abs(b), axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    b_nd = b / scale
    bnorm = np.linalg.norm(b_nd, axis=0)
    n3 = b.shape[0]
    g = np.empty((n3, n3), dtype=np.float32)
    refill = lambda out: _fill32(out, p_nd, e_nd)  # noqa: E731
    refill(g)
    t1 = time.perf_counter()
    solve32, name, threads = _factorize32(g, refill)
    t2 = time.perf_counter()
    x = solve32(b_nd.astype(np.float32)).astype(np.float64)
    history = []
    converged = False
    while True:
        r = b_nd - np.asarray(_matvec_columns(p_nd, e_nd, jnp.asarray(x), block))
        rel = np.linalg.norm(r, axis=0) / np.where(bnorm > 0, bnorm, 1.0)
        history.append(float(np.max(rel)))
        if np.all(rel <= rtol):
            converged = True
            break
        diverging = len(history) > 3 and history[-1] > 10 * history[0]
        if len(history) > max_iter or diverging or not np.all(np.isfinite(rel)):
            break
        x = x + solve32(r.astype(np.float32)).astype(np.float64)
    if not converged:
        raise RuntimeError(
            f"method='refined': iterative refinement did not reach rtol = {rtol:g} "
            f"(relative residual {history[-1]:.2e} after {len(history) - 1} iterations, "
            f"float32 {name}); the matrix is too ill-conditioned for a float32 factor: "
            "use 'dense' or 'gmres'"
        )
    f = x * (scale * ell)
    info = dict(
        method="refined",
        factorization=name,
        blas_threads=threads,
        iterations=len(history) - 1,
        residual=history[-1],
        residuals=history,
        assembly_s=t1 - t0,
        factorization_s=t2 - t1,
        refinement_s=time.perf_counter() - t2,
    )
    return (f[:, 0] if vec else f), info


def solve(
    points,
    eps,
    rhs,
    *,
    method="dense",
    rtol=1e-12,
    block=256,
    restart=60,
    max_steps=2000,
    return_info=False,
):
    """Solve G f = rhs for point forces (rhs = mu u, shape (3N,) or (3N, K)).

    **Arguments:** `points` (N, 3), `eps`, `rhs`, `method`, `rtol` (relative residual per
    column, GMRES and "refined"), `block` (rows of the matrix-free product), `restart`,
    `max_steps` (GMRES; non-convergence raises), `return_info` (also return a dict: method,
    and for "refined" the factorization used, iterations, residuals, timings).

    Methods: "dense", float64 LU of the assembled matrix (jit-able; 8 x (3N)^2 bytes);
    "gmres", lineax GMRES on the blocked matrix-free operator (jit-able, slow to converge);
    "refined", for large tubes: float32 matrix (4 x (3N)^2 bytes) factorized in place by
    float32 Cholesky (float32 LU, with a warning, if Cholesky fails), then float64 iterative
    refinement on the matrix-free residual to `rtol`. Host-side (numpy/scipy), not
    traceable; raises `RuntimeError` if refinement does not converge in 30 iterations.

    **Returns:** f with the shape of `rhs` (N), or (f, info) with `return_info`.
    """
    if method not in ("dense", "gmres", "refined"):
        raise ValueError(
            f"method = {method!r} is invalid: it must be 'dense', 'gmres' or 'refined'"
        )
    if method == "refined" and not is_concrete((points, eps, rhs, rtol)):
        raise TypeError(
            "method='refined' is a host-side (numpy/scipy) solve and cannot be traced "
            "(jit/grad/vmap): call it with concrete arrays, or use 'dense' or 'gmres'"
        )
    eps = check_points(points, eps)
    rhs = jnp.asarray(rhs, dtype=float)
    n = np.shape(points)[0]
    if rhs.shape[0] != 3 * n:
        raise ValueError(f"rhs has shape {rhs.shape}; expected (3N,) or (3N, K) with N = {n}")
    if is_concrete(rtol):
        check_range("rtol", rtol, high=1.0)
    if method == "refined":
        f, info = _solve_refined(points, eps, rhs, float(rtol), int(block))
        f = jnp.asarray(f)
        return (f, info) if return_info else f
    f = _solve(
        jnp.asarray(points, dtype=float),
        eps,
        rhs,
        method,
        rtol,
        int(block),
        int(restart),
        int(max_steps),
    )
    return (f, {"method": method}) if return_info else f
