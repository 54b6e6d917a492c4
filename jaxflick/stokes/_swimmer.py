"""Cell body, flagellum and the free-swimming bacterium from regularized Stokeslets (§I.A, Eq 7).

Frame (see `jaxflick.mesh`): attachment point at the origin, flagellum axis along +x, body
centre at (-a - gap, 0, 0). A forward run: the flagellum spins with angular velocity omega e_x
relative to the body (omega > 0, the hook torque of a motor torque M_M < 0); the left-handed
helix pushes, so the cell swims toward -x (`speed` = -U_x > 0).

Loads reported (all linear in omega):

* `F_x`: x-force the hook exerts on the flagellum (= total force the flagellum exerts on the
  fluid); positive = the hook is compressed (a pusher). The force on the body is -F_x e_x.
* `M_x`: x-torque (about the origin) the hook exerts on the flagellum, = -M_M; the torque on
  the body is M_M e_x (Eq 6 with M_app = 0).

Defaults: body with 800 equal-area points and eps = 0.35 x its point spacing
(`BODY_EPS_RATIO`: the sphere and the Table I spheroid within 1% of Oberbeck's drags,
tests/test_stokes.py); flagellum tube with 7 points per ring, rings as far apart as the points
on a ring (spacing 0.90 r), and eps = 0.44 x that spacing (`FLAGELLUM_EPS_RATIO`: the helix's
thrust, drag and torque coefficients within 2% of the tube's continuum limit,
docs/references.md "Regularization"); the pair rule of `_assembly` joins the two surfaces.
"""

from __future__ import annotations

import functools
import inspect
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from .. import mesh
from .._cache import cached_arrays
from .._validate import check_range, is_concrete
from ._assembly import _solve
from ._resistance import _resistance, rigid_modes

__all__ = [
    "BODY_EPS_RATIO",
    "FLAGELLUM_EPS_RATIO",
    "DEFAULT_N_BODY",
    "DEFAULT_N_PER_RING",
    "body_points",
    "flagellum_points",
    "body_resistance",
    "flagellum_resistance",
    "SwimmerSolution",
    "free_swimmer",
    "loads_at_speed",
    "rotate_x",
]

BODY_EPS_RATIO = 0.35
FLAGELLUM_EPS_RATIO = 0.44
DEFAULT_N_BODY = 800
DEFAULT_N_PER_RING = 7


def rotate_x(points, phase):
    """Rotate points (N, 3) by angle `phase` (rad) about the x axis."""
    c, s = jnp.cos(phase), jnp.sin(phase)
    rot = jnp.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    return points @ rot.T


def body_points(body, *, n=DEFAULT_N_BODY, eps_ratio=BODY_EPS_RATIO, gap=mesh.DEFAULT_GAP):
    """Body surface points (n, 3) centred at (-a - gap, 0, 0) and their eps (n,)."""
    check_range("gap", gap, low_inclusive=True, unit="m")
    check_range("eps_ratio", eps_ratio, high=10.0)
    pts, _, h = mesh.ellipsoid(body.a, body.b, n, center=mesh.body_center(body, gap))
    return pts, jnp.full((pts.shape[0],), eps_ratio * h)


def default_rings(flagellum, n_per_ring=DEFAULT_N_PER_RING):
    """Ring count giving ring spacing = point spacing on a ring, 2 pi r / n_per_ring."""
    dphi = 2 * np.pi * float(flagellum.filament_radius) / n_per_ring
    return int(np.ceil(float(flagellum.length) / dphi)) + 1


def flagellum_points(
    flagellum,
    *,
    n_rings=None,
    n_per_ring=DEFAULT_N_PER_RING,
    eps_ratio=FLAGELLUM_EPS_RATIO,
    phase=0.0,
    max_spacing_ratio=1.0,
):
    """Flagellar tube points (M, 3) at spin phase `phase` (rad about x) and their eps (M,)."""
    check_range("eps_ratio", eps_ratio, high=10.0)
    n_rings = default_rings(flagellum, n_per_ring) if n_rings is None else n_rings
    pts, _, h = mesh.helix_tube(flagellum, n_rings, n_per_ring, max_spacing_ratio=max_spacing_ratio)
    return rotate_x(pts, phase), jnp.full((pts.shape[0],), eps_ratio * h)


def _key(**kw):
    out = {}
    for k, v in kw.items():
        if hasattr(v, "__dataclass_fields__") or hasattr(v, "tree_flatten"):
            v = {f: np.asarray(getattr(v, f)).tolist() for f in v.__dataclass_fields__}
        out[k] = v
    return out


def body_resistance(
    body,
    fluid,
    *,
    n=DEFAULT_N_BODY,
    eps=None,
    eps_ratio=BODY_EPS_RATIO,
    gap=mesh.DEFAULT_GAP,
    method="dense",
    cache=True,
):
    """6 x 6 resistance of the cell body about the attachment point (origin), body frame.

    **Arguments:** `body`, `fluid`; `n` body points; `eps` (m; default eps_ratio x spacing);
    `gap` (pole-to-attachment distance, m; default `mesh.DEFAULT_GAP`, the hook length, as in
    `free_swimmer` where it keeps the first flagellar ring clear of the body; the rigid
    swimmer of Eq 7 neglects the hook and uses gap 0: `swim.Swimmer.from_params` passes it);
    `method` ("dense"/"gmres"); `cache` (on-disk cache keyed by every parameter; skipped
    automatically when the inputs are traced).

    **Returns:** R_c (6, 6), [F; T] = R_c [U; Omega] about the origin (Eq 7). Compare with the
    closed form `spheroid_resistance(body, fluid)`.
    """
    pts, e = body_points(body, n=n, eps_ratio=eps_ratio, gap=gap)
    return _cached_resistance(
        "body_resistance",
        pts,
        e,
        eps,
        fluid,
        method,
        cache and is_concrete((body, fluid, gap, eps)),
        dict(body=body, fluid=fluid, n=n, eps=eps, eps_ratio=eps_ratio, gap=gap),
    )


def _cached_resistance(name, pts, e, eps, fluid, method, use_cache, key):
    """6 x 6 resistance about the origin of `pts` (eps `e`, or the uniform override `eps`),
    from the disk cache under `name` and `key` when `use_cache`."""
    if eps is not None:
        check_range("eps", eps, unit="m")
        e = jnp.full_like(e, eps)

    def compute():
        return {"R": _resistance(pts, e, fluid.viscosity, jnp.zeros(3), method)}

    if not use_cache:
        return compute()["R"]
    return jnp.asarray(cached_arrays(name, _key(**key), compute)["R"])


def flagellum_resistance(
    flagellum,
    fluid,
    *,
    n_rings=None,
    n_per_ring=DEFAULT_N_PER_RING,
    eps=None,
    eps_ratio=FLAGELLUM_EPS_RATIO,
    phase=0.0,
    max_spacing_ratio=1.0,
    method="dense",
    cache=True,
):
    """6 x 6 resistance of the rigid flagellum about the attachment point (origin).

    Flagellum frame: spin phase `phase` (0: the helix as in `mesh.helix_centreline`), axis +x.

    **Arguments:** as `body_resistance`; `n_rings` (default: ring spacing = point spacing on a
    ring), `n_per_ring` (default 7: spacing 0.90 r), `max_spacing_ratio` (the coarsest point
    spacing allowed, in filament radii; see `mesh.helix_tube`).

    **Returns:** R_f (6, 6) (Eq 7). R_f[0, 3] > 0: spinning about +x pushes fluid toward +x.
    """
    pts, e = flagellum_points(
        flagellum,
        n_rings=n_rings,
        n_per_ring=n_per_ring,
        eps_ratio=eps_ratio,
        phase=phase,
        max_spacing_ratio=max_spacing_ratio,
    )
    return _cached_resistance(
        "flagellum_resistance",
        pts,
        e,
        eps,
        fluid,
        method,
        cache and is_concrete((flagellum, fluid, eps, phase)),
        dict(
            flagellum=flagellum,
            fluid=fluid,
            n_rings=n_rings,
            n_per_ring=n_per_ring,
            eps=eps,
            eps_ratio=eps_ratio,
            phase=phase,
            max_spacing_ratio=max_spacing_ratio,
        ),
    )


def check_separation(body, body_pts, body_eps, flag_pts, gap):
    """`ValueError` if flagellar points lie inside the body or within the body's eps of it."""
    if not is_concrete((body_pts, flag_pts)):
        return
    a, b = float(body.a), float(body.b)
    c = -a - float(gap)
    fp = np.asarray(flag_pts)
    inside = ((fp[:, 0] - c) / a) ** 2 + (fp[:, 1] ** 2 + fp[:, 2] ** 2) / b**2 < 1
    if inside.any():
        raise ValueError(
            f"overlapping bodies: {int(inside.sum())} flagellar points lie inside the cell body "
            f"(gap = {float(gap)!r} m); the flagellum must start outside the body"
        )
    bp = np.asarray(body_pts)
    near = fp[fp[:, 0] < c + a + 5 * float(np.max(body_eps)) + 1e-12]
    if near.size:
        dmin = np.sqrt(np.min(np.sum((near[:, None, :] - bp[None]) ** 2, axis=-1)))
        if dmin <= float(np.max(body_eps)):
            raise ValueError(
                f"overlapping bodies: the flagellum comes within {dmin:.3e} m of the body "
                f"surface, less than its regularization eps = {float(np.max(body_eps)):.3e} m; "
                "increase gap (valid: distance > eps) or refine the body"
            )


class SwimmerSolution(NamedTuple):
    """Force- and torque-free swimmer at flagellar rotation rate `omega` (`free_swimmer`,
    `loads_at_speed`); SI, swimmer frame (body axis x, forward = -x).

    **Attributes:**

    - `omega`: rotation rate of the flagellum relative to the body (rad/s).
    - `velocity`: (3,) velocity of the attachment point (m/s); `speed` = -velocity_x.
    - `angular_velocity`: (3,) body angular velocity (rad/s); `flagellum_angular_velocity` (3,)
      = angular_velocity + omega e_x (lab frame).
    - `hook_force`, `hook_torque`: (3,) force (N) and torque about the origin (N m) the hook
      exerts on the flagellum; `F_x`, `M_x` their x parts, `M_M` = -M_x the motor torque.
    - `distance_per_motor_turn`, `distance_per_flagellar_turn`: m per turn of the flagellum
      relative to the body / in the lab frame.
    - `R_total`: (6, 6) rigid resistance of the whole swimmer about the origin.
    - `phase_spread`: (3,) max - min over the flagellar phases of the unit-omega speed, F_x and
      M_x relative to their mean (0 for one phase).
    """

    omega: jnp.ndarray
    velocity: jnp.ndarray
    speed: jnp.ndarray
    angular_velocity: jnp.ndarray
    flagellum_angular_velocity: jnp.ndarray
    hook_force: jnp.ndarray
    hook_torque: jnp.ndarray
    F_x: jnp.ndarray
    M_x: jnp.ndarray
    M_M: jnp.ndarray
    distance_per_motor_turn: jnp.ndarray
    distance_per_flagellar_turn: jnp.ndarray
    R_total: jnp.ndarray
    phase_spread: jnp.ndarray


@functools.partial(jax.jit, static_argnames=("method",))
def _swimmer_unit(body_pts, body_eps, flag_pts, flag_eps, viscosity, method):
    """Force- and torque-free swimmer for omega = 1 rad/s (all outputs linear in omega)."""
    nb = body_pts.shape[0]
    pts = jnp.concatenate([body_pts, flag_pts])
    eps = jnp.concatenate([body_eps, flag_eps])
    k = rigid_modes(pts, jnp.zeros(3))  # (3N, 6): rigid motion of the whole swimmer
    # Extra flagellar spin omega e_x about the axis through the origin (zero on the body).
    spin = jnp.concatenate([jnp.zeros((nb, 3)), jnp.cross(jnp.array([1.0, 0, 0]), flag_pts)])
    rhs = viscosity * jnp.concatenate([k, spin.reshape(-1, 1)], axis=1)
    sol = _solve(pts, eps, rhs, method, 1e-12, 256, 60, 2000)
    r_total = k.T @ sol[:, :6]
    r_total = 0.5 * (r_total + r_total.T)
    b = k.T @ sol[:, 6]
    v = -jnp.linalg.solve(r_total, b)  # K^T f = 0: force- and torque-free
    f = (sol[:, :6] @ v + sol[:, 6]).reshape(-1, 3)
    ff = f[nb:]
    force = jnp.sum(ff, axis=0)
    torque = jnp.sum(jnp.cross(flag_pts, ff), axis=0)
    return {
        "velocity": v[:3],
        "angular_velocity": v[3:],
        "hook_force": force,
        "hook_torque": torque,
        "R_total": r_total,
    }


def _swimmer_arrays(
    body,
    flagellum,
    fluid,
    phase,
    n_body,
    n_rings,
    n_per_ring,
    body_eps_ratio,
    flagellum_eps_ratio,
    gap,
    method,
    cache,
):
    bp, be = body_points(body, n=n_body, eps_ratio=body_eps_ratio, gap=gap)
    fp, fe = flagellum_points(
        flagellum,
        n_rings=n_rings,
        n_per_ring=n_per_ring,
        eps_ratio=flagellum_eps_ratio,
        phase=phase,
    )
    check_separation(body, bp, be, fp, gap)

    def compute():
        return _swimmer_unit(bp, be, fp, fe, fluid.viscosity, method)

    if not cache or not is_concrete((body, flagellum, fluid, phase, gap)):
        return compute()
    key = _key(
        body=body,
        flagellum=flagellum,
        fluid=fluid,
        phase=phase,
        n_body=n_body,
        n_rings=n_rings,
        n_per_ring=n_per_ring,
        body_eps_ratio=body_eps_ratio,
        flagellum_eps_ratio=flagellum_eps_ratio,
        gap=gap,
    )
    return {k: jnp.asarray(v) for k, v in cached_arrays("free_swimmer", key, compute).items()}


def free_swimmer(
    body,
    flagellum,
    fluid,
    omega=1.0,
    *,
    phase=0.0,
    n_body=DEFAULT_N_BODY,
    n_rings=None,
    n_per_ring=DEFAULT_N_PER_RING,
    body_eps_ratio=BODY_EPS_RATIO,
    flagellum_eps_ratio=FLAGELLUM_EPS_RATIO,
    gap=mesh.DEFAULT_GAP,
    method="dense",
    cache=True,
):
    """Free-swimming bacterium: body + rigid flagellum with full hydrodynamic interaction (§I.A).

    The flagellum spins at `omega` (rad/s) about x relative to the body; the whole swimmer is
    force- and torque-free. Unknowns: point forces on both surfaces, the velocity U of the
    attachment point and the body angular velocity Omega_c; the flagellum moves rigidly with
    Omega_c + omega e_x about the origin.

    **Arguments:** `body`, `flagellum`, `fluid`, `omega` (rad/s), `phase` (flagellar spin angle
    about x, rad), resolution keywords as `body_resistance` / `flagellum_resistance` (the eps
    ratios of the two surfaces as `body_eps_ratio`, `flagellum_eps_ratio`), `gap`
    (body pole to attachment, m), `method`, `cache` (the omega = 1 solution is cached on disk).

    **Returns:** `SwimmerSolution` (velocities and loads linear in omega; `phase_spread` 0).
    """
    unit = _swimmer_arrays(
        body,
        flagellum,
        fluid,
        phase,
        n_body,
        n_rings,
        n_per_ring,
        body_eps_ratio,
        flagellum_eps_ratio,
        gap,
        method,
        cache,
    )
    return _scale(unit, omega)


def _scale(unit, omega, phase_spread=None):
    omega = jnp.asarray(omega, dtype=float)
    velocity = unit["velocity"] * omega
    angular_velocity = unit["angular_velocity"] * omega
    hook_force = unit["hook_force"] * omega
    hook_torque = unit["hook_torque"] * omega
    ex = jnp.array([1.0, 0.0, 0.0])
    turn = 2 * jnp.pi
    return SwimmerSolution(
        omega=omega,
        velocity=velocity,
        speed=-velocity[0],
        angular_velocity=angular_velocity,
        flagellum_angular_velocity=angular_velocity + omega * ex,
        hook_force=hook_force,
        hook_torque=hook_torque,
        F_x=hook_force[0],
        M_x=hook_torque[0],
        M_M=-hook_torque[0],
        distance_per_motor_turn=-unit["velocity"][0] * turn,
        distance_per_flagellar_turn=(
            -unit["velocity"][0] * turn / (1.0 + unit["angular_velocity"][0])
        ),
        R_total=unit["R_total"],
        phase_spread=jnp.zeros(3) if phase_spread is None else phase_spread,
    )


# free_swimmer's keywords after `phase`, with their defaults (shared by loads_at_speed).
_SWIMMER_KEYWORDS = {
    k: p.default
    for k, p in inspect.signature(free_swimmer).parameters.items()
    if p.kind is p.KEYWORD_ONLY and k != "phase"
}


def loads_at_speed(
    body,
    flagellum,
    fluid,
    speed,
    *,
    phases=(0.0,),
    **kwargs,
):
    """Hook force and torque of a forward run at the measured swimming `speed` (m/s) (§I.A).

    By linearity, omega = speed / (speed per unit omega); the loads follow. With several
    `phases` the unit-omega results are averaged over those flagellar spin phases (the
    geometry is not axisymmetric; tests/test_stokes_swimmer.py measures the spread).

    **Arguments:** `body`, `flagellum`, `fluid`, `speed` (m/s > 0), `phases` (tuple of rad),
    further keywords as `free_swimmer`.

    **Returns:** `SwimmerSolution` at omega, the phase-averaged unit solutions scaled (its
    `phase_spread` measures the spread over `phases`).
    """
    check_range("speed", speed, unit="m/s")
    unknown = sorted(set(kwargs) - set(_SWIMMER_KEYWORDS))
    if unknown:
        raise TypeError(
            f"loads_at_speed got unknown keywords {unknown}; valid: {sorted(_SWIMMER_KEYWORDS)}"
        )
    kwargs = {**_SWIMMER_KEYWORDS, **kwargs}
    if kwargs["n_rings"] is None and not is_concrete(flagellum):
        raise ValueError(
            "n_rings = None needs concrete flagellum parameters; pass n_rings (an int) to "
            "differentiate with respect to the flagellum"
        )
    if len(phases) < 1:
        raise ValueError("phases = () is invalid: give at least one phase")
    units = [
        _swimmer_arrays(
            body,
            flagellum,
            fluid,
            float(p),
            **kwargs,
        )
        for p in phases
    ]
    unit = jax.tree_util.tree_map(lambda *xs: sum(xs) / len(xs), *units)
    omega = speed / (-unit["velocity"][0])
    trip = jnp.stack(
        [jnp.stack([-u["velocity"][0], u["hook_force"][0], u["hook_torque"][0]]) for u in units]
    )
    return _scale(unit, omega, (trip.max(0) - trip.min(0)) / jnp.abs(trip.mean(0)))
