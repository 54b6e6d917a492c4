"""Discrete extensible Kirchhoff rod (paper Eqs 9-12; Lim, Ferent, Wang & Peskin 2008; Olson,
Lim & Cortez 2013), in the point form, with loads from a discrete energy.

Staggering (documented choice, "point form" of Olson et al.): N + 1 nodes X_k at s_k = k ds,
k = 0..N, each carrying a material frame D_k = R(q_k) (unit quaternion q_k, columns d1, d2,
d3); strains and stress resultants live at the N half points k + 1/2. This is the paper's
Appendix B layout with the index shifted by 1/2: our nodes play the role of the paper's
segment centres (each node is a rigid "segment" with a velocity and an angular velocity, Eqs
B3-B4) and our half points the role of its cross sections. Node 0 is the base (s = 0), node N
the free end (s = L).

Half-point frame: q_{k+1/2} = nlerp(q_k, q_{k+1}, 1/2), the principal square root of the
relative rotation (Lim et al.'s D_{k+1/2} = sqrt(D_{k+1} D_k^T) D_k).
Strains (body components, i = 1, 2, 3):
    sigma_i = d^i_{k+1/2} . (X_{k+1} - X_k) / ds                       (shear, stretch)
    kappa_i = ((d^j_{k+1} - d^j_k) / ds) . d^l_{k+1/2},  (i, j, l) cyclic  (bending, twist)
Energy E = ds sum_{k+1/2} [ 1/2 sum_i b_i (sigma_i - sigma0_i)^2
                            + 1/2 sum_i a_i (kappa_i - Omega_i)^2 ],
b = (GA, GA, EA), a = (EI, EI, GJ) (Eqs 11-12). The intrinsic curvature/twist Omega and
intrinsic strain sigma0 are those of the initial discrete helix, so it is stress free
(F = M = 0 at t = 0, Eq 12's tau_1, tau_3; our frames are parallel transported, so all three
Omega_i may be nonzero).
Stress resultants at half points: F = sum_i b_i (sigma_i - sigma0_i) d^i (Eq 11),
M = sum_i a_i (kappa_i - Omega_i) d^i (Eq 12).
Loads exerted by the rod on the fluid at node k (force g_k, N; torque m_k, N m): minus the
energy gradient, g_k = -dE/dX_k and m_k = -dE/dtheta_k with q_k -> q_k + 1/2 (0, theta_k) q_k.
For the stretching part g_k = F_{k+1/2} - F_{k-1/2} exactly (docs/references.md); the torque agrees
with Lim et al.'s n_k ds to O(ds). Deriving both from one energy makes dE/dt = -L . M L <= 0
for any symmetric positive semidefinite mobility M, so a free rod's energy never increases.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._validate import check_finite, check_range, check_shape
from ..geometry import helix_centreline, nlerp, qbetween, qdot_from_omega, qmat, qmul, qnormalize

_CYC = ((1, 2), (2, 0), (0, 1))  # kappa_i uses (d^j, d^l) with (i, j, l) cyclic, 0-based


def _per_segment(ds):
    """ds as (N, 1) (per-segment rest lengths) or (1,) (uniform), for broadcasting."""
    ds = jnp.asarray(ds)
    return ds.reshape(ds.shape + (1,))


def _strains(x, q, ds):
    """(sigma (N, 3), kappa (N, 3)) at half points, for nodes x (N+1, 3) m, q (N+1, 4);
    `ds` scalar or (N,) rest segment lengths."""
    qh = nlerp(q[:-1], q[1:], 0.5)
    dh = qmat(qh)  # (N, 3, 3), columns d1 d2 d3
    dn = qmat(q)
    dsv = _per_segment(ds)
    dx = (x[1:] - x[:-1]) / dsv
    sigma = jnp.einsum("nji,nj->ni", dh, dx)
    dd = (dn[1:] - dn[:-1]) / dsv[..., None]  # (N, 3, 3): columns (d^j_{k+1} - d^j_k)/ds
    kappa = jnp.stack([jnp.einsum("nc,nc->n", dd[:, :, j], dh[:, :, l]) for j, l in _CYC], axis=-1)
    return sigma, kappa, dh


class Rod(eqx.Module):
    """Stiffnesses and stress-free reference of a discrete Kirchhoff rod (SI units).

    Fields: `EI`, `GJ` (N m^2), `EA`, `GA` (N), `radius` (filament radius, m), `ds` (rest
    node spacing L/N, m), each a scalar or an (N,) array per segment (a rod of several parts,
    e.g. hook + flagellum in `jaxflick.flick`), `x_ref` (N+1, 3) and `q_ref` (N+1, 4) the
    reference (stress-free) nodes and frames in the flagellum's body frame with x_ref[0] = 0,
    `sigma0`, `omega0` (N, 3) the intrinsic strains and curvatures. Build with `helix_rod`
    or `rod_from_shape`.
    """

    EI: jnp.ndarray = eqx.field(converter=jnp.asarray)
    GJ: jnp.ndarray = eqx.field(converter=jnp.asarray)
    EA: jnp.ndarray = eqx.field(converter=jnp.asarray)
    GA: jnp.ndarray = eqx.field(converter=jnp.asarray)
    radius: jnp.ndarray = eqx.field(converter=jnp.asarray)
    ds: jnp.ndarray = eqx.field(converter=jnp.asarray)
    x_ref: jnp.ndarray = eqx.field(converter=jnp.asarray)
    q_ref: jnp.ndarray = eqx.field(converter=jnp.asarray)
    sigma0: jnp.ndarray = eqx.field(converter=jnp.asarray)
    omega0: jnp.ndarray = eqx.field(converter=jnp.asarray)

    @property
    def n_segments(self) -> int:
        """N, the number of segments (half points); nodes are N + 1."""
        return self.x_ref.shape[0] - 1

    def strains(self, x, q):
        """(sigma, kappa), each (N, 3): shear/stretch and bending/twist at half points."""
        s, k, _ = _strains(x, q, self.ds)
        return s, k

    def energy(self, x, q):
        """Elastic energy (J) of nodes x (N+1, 3) m and frames q (N+1, 4)."""
        sigma, kappa, _ = _strains(x, q, self.ds)
        b = jnp.stack([self.GA, self.GA, self.EA], axis=-1)
        a = jnp.stack([self.EI, self.EI, self.GJ], axis=-1)
        dens = b * (sigma - self.sigma0) ** 2 + a * (kappa - self.omega0) ** 2
        return 0.5 * jnp.sum(_per_segment(self.ds) * dens)

    def resultants(self, x, q):
        """Force F and moment M at the half points, (N, 3) each, in the lab frame (Eqs 11-12)."""
        sigma, kappa, dh = _strains(x, q, self.ds)
        b = jnp.stack([self.GA, self.GA, self.EA], axis=-1)
        a = jnp.stack([self.EI, self.EI, self.GJ], axis=-1)
        f = jnp.einsum("nci,ni->nc", dh, b * (sigma - self.sigma0))
        m = jnp.einsum("nci,ni->nc", dh, a * (kappa - self.omega0))
        return f, m

    def loads(self, x, q):
        """Force (N+1, 3) and torque (N+1, 3) the rod exerts on the fluid at each node."""
        theta = jnp.zeros_like(x)

        def e(x_, th):
            return self.energy(x_, q + qdot_from_omega(q, th))

        gx, gth = jax.grad(e, argnums=(0, 1))(x, theta)
        return -gx, -gth


def _frames_by_transport(tangents):
    """Parallel-transported frames (n, 4) with d3 = tangent; d1 of node 0 from e_z -> t_0."""
    t0 = tangents[0]
    ez = jnp.array([0.0, 0.0, 1.0])
    q0 = qbetween(ez, t0)

    def step(q, pair):
        a, b = pair
        qn = qnormalize(qmul(qbetween(a, b), q))
        return qn, qn

    _, qs = jax.lax.scan(step, q0, (tangents[:-1], tangents[1:]))
    return jnp.concatenate([q0[None], qs], axis=0)


def rod_from_shape(points, tangents, *, EI, GJ, EA, GA, radius, length=None, frames=None, ds=None):
    """A stress-free `Rod` whose reference shape is the node set `points` (N+1, 3), m.

    **Arguments:** `points` (N+1, 3) nodes from the base, uniform in arclength unless `ds` is
    given, `tangents` (N+1, 3) unit tangents (frames are parallel transported along them
    unless `frames` (N+1, 4) quaternions are given), stiffnesses (Table I units; scalars or
    (N,) per segment), `radius` (m), `length` (contour length; default the polygon length),
    `ds` ((N,) rest segment lengths, m; default uniform length / N).
    **Returns:** `Rod` with x_ref = points - points[0].
    """
    points = jnp.asarray(points, dtype=jnp.float64)
    tangents = jnp.asarray(tangents, dtype=jnp.float64)
    check_shape("points", points, (None, 3))
    n1 = points.shape[0]
    if n1 < 3:
        raise ValueError(f"points has {n1} nodes; need at least 3 (2 segments)")
    check_shape("tangents", tangents, (n1, 3))
    check_finite("points", points)
    for name, v in (("EI", EI), ("GJ", GJ), ("EA", EA), ("GA", GA), ("radius", radius)):
        check_range(name, v, low=0.0)
    tangents = tangents / jnp.linalg.norm(tangents, axis=1, keepdims=True)
    q = _frames_by_transport(tangents) if frames is None else qnormalize(jnp.asarray(frames))
    x = points - points[0]
    if ds is None:
        if length is None:
            length = jnp.sum(jnp.linalg.norm(x[1:] - x[:-1], axis=1))
        ds = jnp.asarray(length) / (n1 - 1)
    else:
        ds = jnp.asarray(ds, dtype=jnp.float64)
        check_shape("ds", ds, (n1 - 1,))
        check_range("ds", ds, low=0.0, unit="m")
    for name, v in (("EI", EI), ("GJ", GJ), ("EA", EA), ("GA", GA), ("radius", radius)):
        if np.ndim(v) not in (0, 1) or (np.ndim(v) == 1 and np.shape(v)[0] != n1 - 1):
            raise ValueError(
                f"{name} has shape {np.shape(v)}; expected a scalar or ({n1 - 1},) per segment"
            )
    sigma0, omega0, _ = _strains(x, q, ds)
    return Rod(
        EI=EI,
        GJ=GJ,
        EA=EA,
        GA=GA,
        radius=radius,
        ds=ds,
        x_ref=x,
        q_ref=q,
        sigma0=sigma0,
        omega0=omega0,
    )


def helix_rod(flagellum, n_segments: int, *, handed: str = "left"):
    """Stress-free `Rod` on the flagellum's tapered helix with `n_segments` segments (Table I).

    The centreline is `geometry.helix_centreline(flagellum, n_segments + 1)`; `handed` is
    "left" (the flagellum's normal form, `geometry.HANDEDNESS`) or "right".
    """
    if int(n_segments) < 2:
        raise ValueError(f"n_segments = {n_segments} invalid; need >= 2")
    if handed not in ("left", "right"):
        raise ValueError(f"handed = {handed!r} invalid; valid: 'left', 'right'")
    pts, tan, _ = helix_centreline(
        flagellum, int(n_segments) + 1, handedness=-1 if handed == "left" else 1
    )
    return rod_from_shape(
        pts,
        tan,
        EI=flagellum.EI,
        GJ=flagellum.GJ,
        EA=flagellum.EA,
        GA=flagellum.GA,
        radius=flagellum.filament_radius,
        length=flagellum.length,
    )


def straight_rod(length, n_segments: int, *, EI, GJ, EA, GA, radius, direction=(1.0, 0, 0)):
    """Stress-free straight `Rod` of `length` (m) along `direction`, `n_segments` segments."""
    if int(n_segments) < 2:
        raise ValueError(f"n_segments = {n_segments} invalid; need >= 2")
    check_range("length", length, low=0.0)
    d = np.asarray(direction, dtype=float)
    d = d / np.linalg.norm(d)
    s = np.linspace(0.0, float(length), int(n_segments) + 1)
    pts = s[:, None] * d[None]
    tan = np.broadcast_to(d, pts.shape)
    return rod_from_shape(pts, tan, EI=EI, GJ=GJ, EA=EA, GA=GA, radius=radius, length=length)
