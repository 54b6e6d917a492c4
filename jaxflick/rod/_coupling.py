"""Hydrodynamic couplings of the rod: node loads -> node velocities and angular velocities.

Both couplings give a dense mobility matrix M (6n, 6n), ordered per node as
[u_k (3), w_k (3)] = M [g_k (3), m_k (3)] with g, m the force and torque the rod exerts on
the fluid (N, N m) and u, w the node velocity (m/s) and angular velocity (rad/s). Hydrodynamic
interaction with the cell body and hook is ignored, as in the paper (§III.B).

(b) `CentrelineCoupling` — regularized Stokeslets, rotlets and potential dipoles on the
    centreline (Olson, Lim & Cortez 2013, J. Comput. Phys. 238, 169; kernels in
    `jaxflick.stokes._kernels`). No solve: mu u_j = sum_k S(X_j - X_k) g_k + R(..) m_k,
    mu w_j = sum_k R(..) g_k + D(..) m_k. The blob size eps sets the effective filament
    radius: a continuous line of these Stokeslets has perpendicular drag per length for a
    mode of wavenumber k of zeta_perp(k) = 4 pi mu / (K0(k eps) + k eps K1(k eps))
    (`centreline_zeta_perp`), matching slender-body theory for radius a when eps ~ 1.65 a
    (docs/references.md). `centreline_coupling(rod, viscosity)` builds the package's one
    default, used by `jaxflick.flick` and the Fig 4 stage: eps = 1.65 filament radii at each
    node and each node's load spread over its arclength share at `n_sub` quadrature points
    (`sub_points`, counts per node from `quadrature_counts`); with it a rigid helix of 30
    segments has the thrust, drag and torque coefficients of the converged surface tube within
    2% (benchmarks/results_helix.md), where one blob per node (the class's default n_sub = 1)
    loses most of the thrust. `point_mobility` couples to point forces of other bodies.
(a) `SegmentCoupling` — the paper's Appendix B: each node carries a rigid cylinder of length
    ds and filament radius a with `n_rings` x `n_around` surface regularized Stokeslets; the
    segment velocities satisfy per-segment force and torque constraints (Eqs B1-B4). Dense
    solve: resistance R = K^T A^{-1} K (A the surface Stokeslet matrix, K the rigid-motion
    map), mobility M = R^{-1}. Cost O((3 n N_s)^3) per evaluation; it is stop_gradient-ed
    with respect to geometry (so the implicit integrator's Jacobian treats the mobility as
    frozen), hence gradients through coupling (a) are not exact: use (b) for gradients.
"""

from __future__ import annotations

import abc

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._validate import check_range
from ..geometry import cross_matrix, qmat
from ..stokes import blob_coefficients, stokeslet


class AbstractCoupling(eqx.Module):
    """Interface: `mobility(x (n, 3) m, q (n, 4)) -> (6n, 6n)` (see module docstring)."""

    viscosity: eqx.AbstractVar[jnp.ndarray]

    @abc.abstractmethod
    def mobility(self, x, q):
        """Dense mobility (6n, 6n): [u_k, w_k] per node from [g_k, m_k] per node."""


def _blocks_to_matrix(b):
    n = b.shape[0]
    return jnp.transpose(b, (0, 2, 1, 3)).reshape(6 * n, 6 * n)


def sub_points(x, ds, n_sub: int):
    """Quadrature points (N+1, n_sub, 3) spreading each node's load over its arclength share.

    Node k owns [s_k - ds_{k-1}/2, s_k + ds_k/2] of the polygon x (half a segment at the
    ends; `ds` (N,) the rest segment lengths); its load is spread uniformly there, at the
    midpoints of `n_sub` equal bins, along the chords to its neighbours. Without this,
    centreline blobs a segment apart (ds >> eps) act as isolated spheres and a flagellum
    loses the drag anisotropy that makes it propel (tests/test_flick.py, flagellum resistance).
    """
    lo = jnp.concatenate([jnp.zeros(1), 0.5 * ds])  # extent behind node k
    hi = jnp.concatenate([0.5 * ds, jnp.zeros(1)])  # extent ahead of node k
    u = (jnp.arange(n_sub) + 0.5) / n_sub  # bin midpoints in (0, 1)
    off = -lo[:, None] + (lo + hi)[:, None] * u[None, :]  # (N+1, n_sub) arclength offsets
    fwd = jnp.concatenate([(x[1:] - x[:-1]) / ds[:, None], jnp.zeros((1, 3))])
    bwd = jnp.concatenate([jnp.zeros((1, 3)), (x[1:] - x[:-1]) / ds[:, None]])
    direc = jnp.where(off[..., None] >= 0, fwd[:, None, :], bwd[:, None, :])
    return x[:, None, :] + off[..., None] * direc


def quadrature_counts(ds, eps):
    """Sub points per node, ceil(max(ds_{k-1}, ds_k) / eps_k) (>= 1): enough that their
    spacing along the node's arclength share is <= its blob size (NumPy, static).

    **Arguments:** `ds` (N,) segment lengths (m), `eps` (N+1,) or scalar blob sizes (m).
    **Returns:** tuple of N+1 ints.
    """
    ds = np.asarray(ds, dtype=float).reshape(-1)
    eps = np.broadcast_to(np.asarray(eps, dtype=float), (ds.size + 1,))
    span = np.maximum(np.concatenate([[0.0], ds]), np.concatenate([ds, [0.0]]))
    return tuple(int(max(1, np.ceil(a / e))) for a, e in zip(span, eps))


EPS_FACTOR = 1.65  # rod blob / filament radius: slender-body drag (centreline_zeta_perp)


def centreline_coupling(rod, viscosity, *, eps_factor=EPS_FACTOR, n_sub="per_node"):
    """The package's centreline coupling (b) for `rod` (`jaxflick.flick`, the Fig 4 stage).

    **Arguments:** `rod` (`Rod`), `viscosity` (Pa s), `eps_factor` (blob / filament radius, in
    [0.5, 10]; node k takes segment k's radius, the last node the last segment's), `n_sub`:
    "per_node" (default, `quadrature_counts`: sub-point spacing <= the node's eps), "uniform"
    (ceil(max ds / max eps) on every node), an int, or N + 1 ints.

    **Returns:** `CentrelineCoupling` with per-node eps, the rod's ds and the counts.
    """
    check_range("eps_factor", eps_factor, low=0.5, low_inclusive=True, high=10.0)
    n = rod.n_segments
    radius = np.broadcast_to(np.asarray(rod.radius, dtype=float), (n,))
    ds = np.broadcast_to(np.asarray(rod.ds, dtype=float), (n,))
    node_eps = eps_factor * np.concatenate([radius, radius[-1:]])
    if isinstance(n_sub, str):
        if n_sub not in ("per_node", "uniform"):
            raise ValueError(f"n_sub = {n_sub!r} invalid; valid: 'per_node', 'uniform', ints")
        if n_sub == "per_node":
            n_sub = quadrature_counts(ds, node_eps)
        else:
            n_sub = int(np.ceil(float(np.max(ds)) / float(np.max(node_eps))))
    if np.min(n_sub) < 1 or (np.ndim(n_sub) == 1 and len(n_sub) != n + 1):
        raise ValueError(f"n_sub = {n_sub} is invalid: need >= 1 (one or N+1 = {n + 1} counts)")
    return CentrelineCoupling(viscosity, jnp.asarray(node_eps), ds=rod.ds, n_sub=n_sub)


class CentrelineCoupling(AbstractCoupling):
    """Coupling (b): centreline regularized Stokeslets + rotlets + dipoles (Olson et al. 2013).

    **Arguments:**

    - `viscosity` (Pa s).
    - `eps`: blob size (m; a few filament radii), a scalar or one per node (N+1,); a pair
      of nodes uses sqrt((eps_i^2 + eps_j^2) / 2) (`jaxflick.stokes.pair_eps`).
    - `ds`: rest segment lengths (N,) (m), needed when `n_sub` spreads a load.
    - `n_sub`: quadrature points per node (static), an int or a tuple of N+1 ints (e.g.
      `quadrature_counts`): node k's load is spread uniformly over its arclength share at
      `n_sub[k]` points (`sub_points`), and each block of the mobility is the mean of the
      kernel over the points of both nodes. Default 1: one point at the node.

    `mobility` gives the rod-rod block, `point_mobility` the coupling to point forces
    (e.g. a cell body's surface Stokeslets). Nodes sharing a count are evaluated as one
    group, so shapes are static under jit.
    """

    viscosity: jnp.ndarray = eqx.field(converter=jnp.asarray)
    eps: jnp.ndarray = eqx.field(converter=jnp.asarray)
    ds: jnp.ndarray | None = eqx.field(
        default=None, converter=lambda v: None if v is None else jnp.asarray(v)
    )
    n_sub: int | tuple[int, ...] = eqx.field(
        static=True,
        default=1,
        converter=lambda v: int(v) if np.ndim(v) == 0 else tuple(int(k) for k in v),
    )

    def __check_init__(self):
        check_range("CentrelineCoupling.viscosity", self.viscosity, low=0.0, unit="Pa s")
        check_range("CentrelineCoupling.eps", self.eps, low=0.0, high=1e-3, unit="m")
        counts = (self.n_sub,) if isinstance(self.n_sub, int) else self.n_sub
        if min(counts) < 1:
            raise ValueError(f"CentrelineCoupling.n_sub = {self.n_sub} is invalid: need >= 1")
        if max(counts) > 1 and self.ds is None:
            raise ValueError(
                f"CentrelineCoupling.n_sub = {self.n_sub} spreads loads: give ds (N,), the "
                "rest segment lengths"
            )
        if self.ds is not None:
            check_range("CentrelineCoupling.ds", self.ds, low=0.0, unit="m")

    def _groups(self, n):
        """[(node indices (static), count)] by quadrature count, nodes in increasing order."""
        if isinstance(self.n_sub, int):
            return [(np.arange(n), self.n_sub)]
        if len(self.n_sub) != n:
            raise ValueError(
                f"CentrelineCoupling.n_sub has {len(self.n_sub)} entries for {n} nodes"
            )
        counts = np.asarray(self.n_sub)
        return [(np.flatnonzero(counts == c), int(c)) for c in np.unique(counts)]

    def _group_points(self, x):
        """[(node indices (static), points (n_g, count, 3), eps (n_g,))] per quadrature count
        (`_groups`): each node's `sub_points` (one point at the node without `ds`)."""
        n = x.shape[0]
        eps = jnp.broadcast_to(self.eps, (n,))
        out = []
        for idx, c in self._groups(n):
            if self.ds is None:
                pts = x[:, None, :]
            else:
                pts = sub_points(x, jnp.broadcast_to(self.ds, (n - 1,)), c)
            out.append((idx, pts[idx], eps[idx]))
        return out

    def mobility(self, x, q):
        """Rod-rod mobility (6n, 6n) at nodes x (n, 3) (q unused: isotropic blobs)."""
        del q
        n = x.shape[0]
        groups = self._group_points(x)
        b = jnp.zeros((n, n, 6, 6), dtype=x.dtype)
        for ia, pa, ea in groups:
            for ib, pb, eb in groups:
                b = b.at[np.ix_(ia, ib)].set(_mean_rod_blocks(pa, ea, pb, eb))
        return _blocks_to_matrix(b) / self.viscosity

    def point_mobility(self, x, points, points_eps):
        """[u; w] (6n) at the nodes from forces at `points` (n_p, 3) with blob sizes
        `points_eps` (n_p,) (pair eps as in `mobility`): (6n, 3 n_p). Its transpose gives
        the velocity at the points from the node forces (the mobility is symmetric)."""
        n, n_p = x.shape[0], points.shape[0]
        pe = jnp.broadcast_to(jnp.asarray(points_eps), (n_p,))
        b = jnp.zeros((n, n_p, 6, 3), dtype=x.dtype)
        for ia, pa, ea in self._group_points(x):
            b = b.at[ia].set(_mean_point_blocks(pa, ea, points, pe))
        return jnp.transpose(b, (0, 2, 1, 3)).reshape(6 * n, 3 * n_p) / self.viscosity


def _coefficients(pa, ea, pb, eb):
    """Displacements u (na, ka, nb, kb, 3) from the points pb (nb, kb, 3) to pa (na, ka, 3)
    and the kernels' `blob_coefficients` there, the pair eps of node blob sizes ea (na,),
    eb (nb,) (`jaxflick.stokes.pair_eps`)."""
    u = pa[:, :, None, None, :] - pb[None, None, :, :, :]
    r2 = jnp.sum(u * u, -1)
    e2 = 0.5 * (ea[:, None, None, None] ** 2 + eb[None, None, :, None] ** 2)
    return u, blob_coefficients(r2, e2)


def _symmetric(diag, comps):
    """diag I + the symmetric matrix of comps (xx, yy, zz, xy, xz, yz), batched (..., 3, 3)."""
    xx, yy, zz, xy, xz, yz = comps
    return jnp.stack(
        [
            jnp.stack([diag + xx, xy, xz], -1),
            jnp.stack([xy, diag + yy, yz], -1),
            jnp.stack([xz, yz, diag + zz], -1),
        ],
        -2,
    )


_PAIRS = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))


def _kernel_means(u, c, axes, torque_source):
    """Means over `axes` of the Stokeslet (h1 I + h2 u u^T), the rotlet's vector (q u; R =
    -[q u]_x / 2) and, with `torque_source`, the dipole (d1 I + d2 u u^T) / 4, from the
    coefficients' scalars, without forming each pair's 3 x 3 blocks."""
    comp = [u[..., k] for k in range(3)]
    uu = [comp[i] * comp[j] for i, j in _PAIRS]
    m = lambda a: jnp.mean(a, axis=axes)  # noqa: E731
    s = _symmetric(m(c.h1), [m(c.h2 * p) for p in uu])
    qu = jnp.stack([m(c.q * comp[k]) for k in range(3)], -1)
    z = jnp.zeros_like(qu[..., 0])
    r = -0.5 * jnp.stack(
        [
            jnp.stack([z, -qu[..., 2], qu[..., 1]], -1),
            jnp.stack([qu[..., 2], z, -qu[..., 0]], -1),
            jnp.stack([-qu[..., 1], qu[..., 0], z], -1),
        ],
        -2,
    )  # -[q u]_x / 2
    d = 0.25 * _symmetric(m(c.d1), [m(c.d2 * p) for p in uu]) if torque_source else None
    return s, r, d


def _mean_rod_blocks(pa, ea, pb, eb):
    """(na, nb, 6, 6) blocks [[S, R], [R, D]] of node pairs, each the mean of the kernels
    over the points of both nodes (pa (na, ka, 3), pb (nb, kb, 3); module doc (b))."""
    u, c = _coefficients(pa, ea, pb, eb)
    s, r, d = _kernel_means(u, c, (1, 3), True)
    return jnp.concatenate([jnp.concatenate([s, r], -1), jnp.concatenate([r, d], -1)], -2)


def _mean_point_blocks(pa, ea, points, pe):
    """(na, n_p, 6, 3) blocks [S; R] from point forces (n_p, 3) (blob sizes pe) to the nodes,
    each the mean over the node's points pa (na, ka, 3)."""
    u = pa[:, :, None, :] - points[None, None, :, :]  # (na, ka, n_p, 3)
    e2 = 0.5 * (ea[:, None, None] ** 2 + pe[None, None, :] ** 2)
    c = blob_coefficients(jnp.sum(u * u, -1), e2)
    s, r, _ = _kernel_means(u, c, 1, False)
    return jnp.concatenate([s, r], -2)


def centreline_zeta_perp(k, eps, viscosity):
    """Perpendicular drag per length, zeta_perp(k) = 4 pi mu / (K0(k eps) + k eps K1(k eps)).

    For a straight, infinitely long, continuous line of regularized Stokeslets (blob of
    Cortez et al. 2005) carrying a perpendicular force density f e^{iks}: the velocity is
    u = (f / (8 pi mu)) int (r^2 + 2 eps^2)/(r^2 + eps^2)^{3/2} cos(k r) dr
      = f (K0(k eps) + k eps K1(k eps)) / (4 pi mu), K_n modified Bessel functions.
    NumPy/SciPy (not traced).
    """
    from scipy.special import k0, k1

    ke = np.asarray(k, dtype=float) * float(eps)
    return 4 * np.pi * float(viscosity) / (k0(ke) + ke * k1(ke))


class SegmentCoupling(AbstractCoupling):
    """Coupling (a), the paper's: rigid cylinders with surface regularized Stokeslets (App. B).

    **Arguments:** `viscosity` (Pa s), `radius` (filament radius a, m), `length` (cylinder
    length, m; the node spacing ds), `eps` (surface blob size, m; default 0.5 x the mean
    surface point spacing), `n_around` (points per ring), `n_rings` (rings per segment).
    """

    viscosity: jnp.ndarray = eqx.field(converter=jnp.asarray)
    radius: jnp.ndarray = eqx.field(converter=jnp.asarray)
    length: jnp.ndarray = eqx.field(converter=jnp.asarray)
    eps: jnp.ndarray = eqx.field(converter=jnp.asarray)
    n_around: int = eqx.field(static=True, default=6)
    n_rings: int = eqx.field(static=True, default=3)

    def __check_init__(self):
        check_range("SegmentCoupling.viscosity", self.viscosity, low=0.0, unit="Pa s")
        check_range("SegmentCoupling.radius", self.radius, low=0.0, unit="m")
        check_range("SegmentCoupling.length", self.length, low=0.0, unit="m")
        check_range("SegmentCoupling.eps", self.eps, low=0.0, unit="m")
        if self.n_around < 3 or self.n_rings < 1:
            raise ValueError(
                f"n_around = {self.n_around} (>= 3) and n_rings = {self.n_rings} (>= 1) required"
            )

    @staticmethod
    def default_eps(radius, length, n_around, n_rings):
        """0.5 x the mean surface point spacing sqrt(2 pi a ds / N_s)."""
        return 0.5 * np.sqrt(2 * np.pi * float(radius) * float(length) / (n_around * n_rings))

    def surface_points(self, x, q):
        """Surface points (n, N_s, 3) of the node cylinders, and their offsets from x_k."""
        d = qmat(q)
        phi = 2 * jnp.pi * jnp.arange(self.n_around) / self.n_around
        s = (-0.5 + (jnp.arange(self.n_rings) + 0.5) / self.n_rings) * self.length
        # stagger alternate rings by half the angular spacing
        ph = phi[None, :] + (jnp.arange(self.n_rings)[:, None] % 2) * jnp.pi / self.n_around
        c, sn = jnp.cos(ph).reshape(-1), jnp.sin(ph).reshape(-1)
        ss = jnp.repeat(s, self.n_around)
        off = (
            self.radius
            * (c[None, :, None] * d[:, None, :, 0] + sn[None, :, None] * d[:, None, :, 1])
            + ss[None, :, None] * d[:, None, :, 2]
        )
        return x[:, None, :] + off, off

    def mobility(self, x, q):
        x = jax.lax.stop_gradient(x)
        q = jax.lax.stop_gradient(q)
        n = x.shape[0]
        pts, off = self.surface_points(x, q)
        ns = pts.shape[1]
        p = pts.reshape(-1, 3)
        sk = jax.vmap(jax.vmap(lambda a, b: stokeslet(a - b, self.eps), (None, 0)), (0, None))
        a = jnp.transpose(sk(p, p), (0, 2, 1, 3)).reshape(3 * n * ns, 3 * n * ns)
        a = a / self.viscosity
        eye = jnp.broadcast_to(jnp.eye(3), (n, ns, 3, 3))
        ox = jax.vmap(jax.vmap(cross_matrix))(off)  # [r]_x
        kblk = jnp.concatenate([eye, -ox], axis=-1)  # (n, ns, 3, 6): u_p = U - r x ... = U + W x r
        kmat = jnp.zeros((n, ns, 3, n, 6))
        kmat = kmat.at[jnp.arange(n), :, :, jnp.arange(n), :].set(kblk)
        kmat = kmat.reshape(3 * n * ns, 6 * n)
        res = kmat.T @ jnp.linalg.solve(a, kmat)
        res = 0.5 * (res + res.T)
        return jnp.linalg.inv(res)
