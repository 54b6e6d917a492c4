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
    (docs/references.md). Default eps = 3 filament radii (a few radii, smoother kernel; see the
    sensitivity study in benchmarks/results_rod.md).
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
from ..stokes import dipole, rotlet, stokeslet


class AbstractCoupling(eqx.Module):
    """Interface: `mobility(x (n, 3) m, q (n, 4)) -> (6n, 6n)` (see module docstring)."""

    viscosity: eqx.AbstractVar[jnp.ndarray]

    @abc.abstractmethod
    def mobility(self, x, q):
        """Dense mobility (6n, 6n): [u_k, w_k] per node from [g_k, m_k] per node."""


def _blocks_to_matrix(b):
    n = b.shape[0]
    return jnp.transpose(b, (0, 2, 1, 3)).reshape(6 * n, 6 * n)


class CentrelineCoupling(AbstractCoupling):
    """Coupling (b): centreline regularized Stokeslets + rotlets + dipoles (Olson et al. 2013).

    **Arguments:** `viscosity` (Pa s), `eps` (blob size, m; a few filament radii).
    """

    viscosity: jnp.ndarray = eqx.field(converter=jnp.asarray)
    eps: jnp.ndarray = eqx.field(converter=jnp.asarray)

    def __check_init__(self):
        check_range("CentrelineCoupling.viscosity", self.viscosity, low=0.0, unit="Pa s")
        check_range("CentrelineCoupling.eps", self.eps, low=0.0, high=1e-3, unit="m")

    def mobility(self, x, q):
        del q
        eps = self.eps

        def pair(xi, xj):
            xh = xi - xj
            s, r, d = stokeslet(xh, eps), rotlet(xh, eps), dipole(xh, eps)
            return jnp.block([[s, r], [r, d]])

        b = jax.vmap(jax.vmap(pair, (None, 0)), (0, None))(x, x)
        return _blocks_to_matrix(b) / self.viscosity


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
