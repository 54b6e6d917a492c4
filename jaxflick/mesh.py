"""Discretizations of the swimmer: tapered helical flagellum (centreline, tube) and ellipsoid body.

Frames and conventions (used by `jaxflick.stokes`, `jaxflick.rft` and the swimming code):

* The flagellum is attached at the origin and its helix axis runs along +x. The centreline is the
  tapered helix of Higdon (1979) (docs/references.md, "Shapes"; implemented once in
  `jaxflick.geometry`, re-exported here), with s the *axial* coordinate:

      x = s,  y = R (1 - exp(-kE^2 s^2)) cos(k s),  z = h R (1 - exp(-kE^2 s^2)) sin(k s),

  k = 2 pi / P, kE = taper * k, and h = `HANDEDNESS` = -1 (a **left-handed** helix, the normal
  form of bacterial flagella). The axial extent s_max is solved so that the contour length is
  the flagellum's `length` (about 3.97 um for Table I).
* Sign convention that makes a forward run push the cell: the motor torque M_M < 0 puts a hook
  torque -M_M x (along +x, "CCW" seen from the flagellar tip) on the flagellum, which then spins
  with angular velocity along +x relative to the body. With h = -1 that rotation drives fluid
  toward +x, so the flagellum is pushed toward -x, where the cell body lies: the swimmer moves
  toward -x with the flagellum trailing (a pusher). `tests/test_mesh.py` and
  `tests/test_stokes_swimmer.py` check this with resistive-force theory and with the full
  regularized-Stokeslet swimmer.
* The cell body is a prolate ellipsoid with semi-axes a (along x) and b. `ellipsoid` centres it
  at `center` (default the origin); for the swimmer the body centre sits at (-a - gap, 0, 0)
  so that its pole is a distance `gap` behind the attachment point (`body_center`). The hook
  (100 nm) is hydrodynamically neglected, as in the paper (§II.A); `gap` defaults to the hook
  length, which also keeps the first flagellar ring clear of the body surface.

Every function is differentiable in the geometric parameters (axial extent by Newton
iterations with an implicit-function correction step, arclength inversion likewise), with the
point counts as static Python integers.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ._validate import check_range
from .geometry import HANDEDNESS as HANDEDNESS
from .geometry import check_flagellum
from .geometry import helix_axial_extent as helix_axial_extent
from .geometry import helix_centreline as helix_centreline
from .params import Hook

__all__ = [
    "HANDEDNESS",
    "DEFAULT_GAP",
    "helix_axial_extent",
    "helix_centreline",
    "helix_tube",
    "ellipsoid",
    "ellipsoid_area",
    "body_center",
    "nearest_neighbour_distances",
]

#: Default gap (m) between the body pole and the attachment point: the hook length L_H.
DEFAULT_GAP = float(Hook().length)

# Gauss-Legendre nodes/weights on [-1, 1] for the smooth cap-area integrands.
_GL_X, _GL_W = (jnp.asarray(v) for v in np.polynomial.legendre.leggauss(48))
_NEWTON_STEPS = 30


def _ring_frame(tangent):
    """Unit normals (n1, n2) perpendicular to `tangent` (..., 3), from e_y projected out.

    For the flagellar helix |t_y| <= sin(pitch angle) < 1, so e_y is never parallel to t.
    """
    ey = jnp.array([0.0, 1.0, 0.0])
    n1 = ey - jnp.sum(ey * tangent, axis=-1, keepdims=True) * tangent
    n1 = n1 / jnp.linalg.norm(n1, axis=-1, keepdims=True)
    n2 = jnp.cross(tangent, n1)
    return n1, n2


def helix_tube(flagellum, n_rings, n_per_ring, *, handedness=None, max_spacing_ratio=1.0):
    """Surface points of the tube of radius r (filament_radius) around the helix centreline.

    Rings of `n_per_ring` points at `n_rings` arclength stations (uniform in arclength, 0 to L),
    alternate rings offset by half an angular step. The tube ends are open rings.

    **Arguments:** `flagellum`, `n_rings` (>= 2), `n_per_ring` (>= 3), `handedness` (see
    `helix_centreline`), `max_spacing_ratio` (largest allowed spacing / filament radius; the
    resolution rule is 1: a coarser surface does not resolve the filament).

    **Returns:** `(points, weights, spacing)`: points (n_rings * n_per_ring, 3) in m, area
    weights (n_rings * n_per_ring,) in m^2 (2 pi r ds / n_per_ring, half at the end rings), and
    the scalar spacing max(ds, 2 pi r / n_per_ring) (m).

    **Raises:** `ValueError` when the spacing exceeds `max_spacing_ratio` * r.
    """
    check_flagellum(flagellum)
    n_rings, n_per_ring = int(n_rings), int(n_per_ring)
    if n_rings < 2 or n_per_ring < 3:
        raise ValueError(
            f"n_rings = {n_rings}, n_per_ring = {n_per_ring} are invalid: need n_rings >= 2 "
            "and n_per_ring >= 3"
        )
    r = flagellum.filament_radius
    ds = flagellum.length / (n_rings - 1)
    dphi = 2 * jnp.pi * r / n_per_ring
    spacing = jnp.maximum(ds, dphi)
    from ._validate import is_concrete

    if is_concrete(flagellum) and float(spacing) > max_spacing_ratio * float(r):
        need_rings = int(np.ceil(float(flagellum.length) / (max_spacing_ratio * float(r)))) + 1
        need_ring = int(np.ceil(2 * np.pi / max_spacing_ratio))
        raise ValueError(
            f"helix_tube spacing = {float(spacing):.3e} m (n_rings = {n_rings}, n_per_ring = "
            f"{n_per_ring}) is coarser than {max_spacing_ratio} x the filament radius "
            f"{float(r):.3e} m; the tube is not resolved: use n_rings >= {need_rings} and "
            f"n_per_ring >= {need_ring}"
        )
    centre, tangent, _ = helix_centreline(flagellum, n_rings, handedness=handedness)
    points = _tube(centre, tangent, r, n_per_ring)
    return points, _tube_weights(r, ds, n_rings, n_per_ring), spacing


def _tube(centre, tangent, r, n_per_ring):
    n1, n2 = _ring_frame(tangent)
    n_rings = centre.shape[0]
    offset = 0.5 * (jnp.arange(n_rings) % 2)
    ang = 2 * jnp.pi * (jnp.arange(n_per_ring)[None, :] + offset[:, None]) / n_per_ring
    pts = (
        centre[:, None, :]
        + r * jnp.cos(ang)[..., None] * n1[:, None, :]
        + r * jnp.sin(ang)[..., None] * n2[:, None, :]
    )
    return pts.reshape(-1, 3)


def _tube_weights(r, ds, n_rings, n_per_ring):
    w = jnp.ones((n_rings, n_per_ring)) * (2 * jnp.pi * r * ds / n_per_ring)
    w = w.at[0].multiply(0.5).at[-1].multiply(0.5)
    return w.reshape(-1)


# ----------------------------------------------------------------------------- ellipsoid


def _cap_area(u, a, b):
    """Area of the prolate-spheroid cap x/a in [u, 1]: 2 pi b int_u^1 sqrt(a^2 - c^2 v^2) dv."""
    c2 = a**2 - b**2
    v = 0.5 * (1 - u) * _GL_X + 0.5 * (1 + u)
    return jnp.pi * b * (1 - u) * jnp.sum(_GL_W * jnp.sqrt(a**2 - c2 * v**2))


def ellipsoid_area(a, b):
    """Surface area (m^2) of the prolate spheroid with semi-axes a (along x) >= b."""
    return _cap_area(-1.0, a, b)


def _invert_cap(target, a, b):
    """u with cap_area(u) = target; d(cap)/du = -2 pi b sqrt(a^2 - c^2 u^2) never vanishes."""
    As, bs, ts = (jax.lax.stop_gradient(v) for v in (a, b, target))
    total = _cap_area(-1.0, As, bs)
    u0 = 1 - 2 * ts / total

    def deriv(u, a_, b_):
        return -2 * jnp.pi * b_ * jnp.sqrt(a_**2 - (a_**2 - b_**2) * u**2)

    def step(_, u):
        u = u - (_cap_area(u, As, bs) - ts) / deriv(u, As, bs)
        return jnp.clip(u, -1.0, 1.0)

    u = jax.lax.stop_gradient(jax.lax.fori_loop(0, _NEWTON_STEPS, step, u0))
    return u - (_cap_area(u, a, b) - target) / deriv(u, a, b)


@jax.jit
def _ellipsoid(a, b, center, i):
    n = i.shape[0]
    total = ellipsoid_area(a, b)
    target = (i + 0.5) / n * total
    u = jax.vmap(_invert_cap, (0, None, None))(target, a, b)
    phi = i * (jnp.pi * (3.0 - jnp.sqrt(5.0)))  # golden angle (Fibonacci spiral)
    rho = b * jnp.sqrt(1 - u**2)
    pts = jnp.stack([a * u, rho * jnp.cos(phi), rho * jnp.sin(phi)], axis=-1) + center
    weights = jnp.full((n,), total / n)
    return pts, weights, jnp.sqrt(total / n)


def ellipsoid(a, b, n, *, center=None):
    """Quasi-uniform surface points of a prolate ellipsoid (semi-axes a along x, b along y, z).

    Equal-area Fibonacci spiral: point i sits where the cap x/a in [u_i, 1] has area
    (i + 1/2) / n of the total, at azimuth i x golden angle.

    **Arguments:** `a`, `b` (m, a >= b > 0), `n` (point count, static int >= 12), `center`
    ((3,) m; default the origin; the swimmer uses `body_center(body, gap)`).

    **Returns:** `(points, weights, spacing)`: points (n, 3), equal area weights (n,) (m^2),
    and the mean spacing sqrt(area / n) (m). Differentiable in a, b and center.
    """
    check_range("a", a)
    check_range("b", b)
    n = int(n)
    if n < 12:
        raise ValueError(f"n = {n} is invalid: an ellipsoid needs n >= 12 points")
    from ._validate import is_concrete

    if is_concrete((a, b)) and float(b) > float(a) * (1 + 1e-12):
        raise ValueError(f"b = {float(b)!r} m exceeds a = {float(a)!r} m; the body is prolate")
    a = jnp.asarray(a, dtype=float)
    b = jnp.asarray(b, dtype=float)
    center = jnp.zeros(3) if center is None else jnp.asarray(center, dtype=float)
    return _ellipsoid(a, b, center, jnp.arange(n, dtype=float))


def body_center(body, gap=DEFAULT_GAP):
    """Centre (3,) of the swimmer's body: (-a - gap, 0, 0), its pole `gap` behind the origin."""
    return jnp.stack([-body.a - gap, jnp.zeros_like(body.a), jnp.zeros_like(body.a)])


def nearest_neighbour_distances(points):
    """Distance from each point (N, 3) to its nearest other point, (N,) (NumPy; diagnostics)."""
    p = np.asarray(points)
    d2 = np.sum((p[:, None, :] - p[None, :, :]) ** 2, axis=-1)
    np.fill_diagonal(d2, np.inf)
    return np.sqrt(d2.min(axis=1))
