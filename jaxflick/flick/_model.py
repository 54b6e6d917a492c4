"""The coupled swimmer of a flick: rigid body, flexible hook, flexible flagellum, one fluid.

Geometry (body frame, as `jaxflick.mesh`): the hook base sits at the origin on the body's
rear pole (body centre at (-a - gap, 0, 0), default gap 0), the hook runs along +x for L_H,
and the tapered left-handed helix of the flagellum continues from the hook's end. Hook and
flagellum are ONE discrete Kirchhoff rod (`jaxflick.rod.Rod` with per-segment rest lengths
and stiffnesses): `n_hook` segments of L_H / n_hook, then `n_flagellum` segments of L /
n_flagellum; node `n_hook` is the hook-flagellum junction.

Hydrodynamics (every pair interacts; nothing neglected): the body carries `n_body` surface
regularized Stokeslets (Cortez et al. 2005), the rod nodes centreline regularized Stokeslets,
rotlets and dipoles (Olson, Lim & Cortez 2013) with blob size eps = `eps_factor` x the local
filament radius (hook or flagellum); a pair uses sqrt((eps_i^2 + eps_j^2) / 2)
(`jaxflick.stokes.pair_eps`), each node's load spread over its arclength share at
quadrature points (`jaxflick.rod.CentrelineCoupling`, the rod's coupling with one eps and
one quadrature count per node). With mobilities A (u = A f),

    u_body = A_bb f + A_br L,   [u; w]_rod = A_rb f + A_rr L,

and the body rigid, f = A_bb^{-1} (K xi - A_br L) with K the body's rigid modes and xi =
(U, W) its velocity and angular velocity about the origin (body axes). The rod's velocities
are then [u; w] = G xi + M_eff L with G = A_rb A_bb^{-1} K and the Schur complement M_eff =
A_rr - A_rb A_bb^{-1} A_br. The body is rigid and the Stokeslet is rotation invariant, so
A_bb^{-1} is computed once, in the body frame, at construction (`body_inverse`), and all
of the dynamics is evaluated in body axes.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import mesh
from .._validate import check_range
from ..params import CellBody, Flagellum, Fluid, Hook, Motor
from ..rod import EPS_FACTOR, CentrelineCoupling, Rod, centreline_coupling, rod_from_shape
from ..stokes import BODY_EPS_RATIO, assemble, rigid_modes, rigid_node_modes
from ._stiffness import AbstractHookStiffness, ConstantStiffness

__all__ = [
    "FlickSwimmer",
    "flick_swimmer",
    "swimmer_rod",
    "hydro_matrices",
    "full_mobility",
    "CONTACT_WIDTH",
    "contact_ramp",
    "contact_energy",
    "contact_forces",
    "contact_jacobian",
]

#: m, the default rounding of the contact penalty's onset (`contact_ramp`): 2% of the hook's
#: radius, small against the 1 nm a 200 pN load pushes a node into contact
CONTACT_WIDTH = 2e-10


class FlickSwimmer(eqx.Module):
    """Body + hook + flagellum with their hydrodynamics (SI units; build with `flick_swimmer`).

    Fields: `rod` (hook + flagellum, reference in body axes, node 0 at the origin), `n_hook`
    (static), `coupling` (the rod's `jaxflick.rod.CentrelineCoupling`: blob size per node,
    quadrature points per node), `body_points` (n_b, 3) and `body_eps` (n_b,) in body axes,
    `body_inverse` (3 n_b, 3 n_b) = A_bb^{-1} (N s/m), `viscosity`, `motor`
    (`jaxflick.params.Motor`: torque > 0 is a forward run, spinning the flagellum about +x
    relative to the body; its torque-speed law in Hz, `motor_torque_at`), `hook_stiffness`
    (EI(t)), `hook_twist_ratio` (GJ / EI of the hook),
    `body` (the CellBody), `gap`, `contact_stiffness` (N/m, the steric penalty of
    `contact_energy`; 0: none), `contact_width` (m, the rounding of its onset,
    `contact_ramp`), `interaction` (static; False drops the body-rod
    hydrodynamic interaction, the paper's Eq 7 assumption, to isolate its effect).
    """

    rod: Rod
    n_hook: int = eqx.field(static=True)
    coupling: CentrelineCoupling
    body_points: jnp.ndarray
    body_eps: jnp.ndarray
    body_inverse: jnp.ndarray
    viscosity: jnp.ndarray
    motor: Motor
    hook_stiffness: AbstractHookStiffness
    hook_twist_ratio: jnp.ndarray
    body: CellBody
    gap: jnp.ndarray
    contact_stiffness: jnp.ndarray
    contact_width: jnp.ndarray
    interaction: bool = eqx.field(static=True, default=True)

    @property
    def n_nodes(self) -> int:
        return self.rod.x_ref.shape[0]

    @property
    def motor_torque(self):
        """The motor's torque below the knee of its law (N m; > 0: forward run)."""
        return self.motor.torque

    @property
    def node_eps(self):
        """Blob size of each rod node (N+1,) (m)."""
        return self.coupling.eps

    @property
    def n_sub(self) -> tuple[int, ...]:
        """Quadrature points of each rod node (N+1 ints, static)."""
        n = self.coupling.n_sub
        return (n,) * self.n_nodes if isinstance(n, int) else n

    def rod_at(self, t) -> Rod:
        """The rod with the hook's EI and GJ of time t (per-segment arrays)."""
        ei = self.hook_stiffness.EI(t)
        hook = jnp.arange(self.rod.n_segments) < self.n_hook
        return eqx.tree_at(
            lambda r: (r.EI, r.GJ),
            self.rod,
            (
                jnp.where(hook, ei, self.rod.EI),
                jnp.where(hook, self.hook_twist_ratio * ei, self.rod.GJ),
            ),
        )

    def motor_torque_at(self, psi_dot):
        """Motor torque (N m) at motor rate `psi_dot` (rad/s, relative to the body).

        Constant (`motor.torque`, the paper's "nearly constant motor torque") up to the knee
        speed 2 pi `motor.knee_hz`, then falling linearly to zero at 2 pi `motor.zero_hz`
        and negative beyond (a motor driven faster than its zero-torque speed resists);
        constant at every speed when the motor has no law. Speeds count in the sense the
        torque drives.
        """
        t0 = self.motor.torque
        if self.motor.knee_hz is None:
            return t0 + 0.0 * psi_dot
        knee, zero = 2 * jnp.pi * self.motor.knee_hz, 2 * jnp.pi * self.motor.zero_hz
        slope = (jnp.sign(t0) * psi_dot - knee) / (zero - knee)
        return t0 * (1.0 - jnp.maximum(slope, 0.0))

    def k_h(self, t=0.0):
        """k_H = EI / (|M_M| L_H) of the hook at time t (paper §II.B)."""
        return self.hook_stiffness.EI(jnp.asarray(t)) / (
            jnp.abs(self.motor_torque) * jnp.sum(self.rod.ds[: self.n_hook])
        )


def swimmer_rod(hook: Hook, flagellum: Flagellum, n_hook: int, n_flagellum: int, hook_ei=None):
    """Hook (straight, along +x) + tapered helix as one stress-free `Rod` (body axes).

    **Arguments:** `hook`, `flagellum` (Table I), `n_hook` (>= 1) and `n_flagellum` (>= 2)
    segments, `hook_ei` (default `hook.EI`). Hook EA, GA are the flagellum's (the hook's are
    not measured; its stretching is negligible either way), GJ = EI x hook.GJ / hook.EI.
    **Returns:** `Rod` with n_hook + n_flagellum segments.
    """
    if int(n_hook) < 1 or int(n_flagellum) < 2:
        raise ValueError(
            f"n_hook = {n_hook} (valid >= 1) and n_flagellum = {n_flagellum} (valid >= 2)"
        )
    nh, nf = int(n_hook), int(n_flagellum)
    lh = float(hook.length)
    fp, ft, _ = mesh.helix_centreline(flagellum, nf + 1)
    fp, ft = np.asarray(fp), np.asarray(ft)
    hx = np.linspace(0.0, lh, nh + 1)
    pts = np.concatenate([np.stack([hx, 0 * hx, 0 * hx], 1), fp[1:] + [lh, 0.0, 0.0]])
    tan = np.concatenate([np.tile([1.0, 0.0, 0.0], (nh + 1, 1)), ft[1:]])
    ds = np.concatenate([np.full(nh, lh / nh), np.full(nf, float(flagellum.length) / nf)])
    is_hook = np.arange(nh + nf) < nh
    ei_h = float(hook.EI if hook_ei is None else hook_ei)
    ratio = float(hook.GJ) / float(hook.EI)

    def per(h, f):
        return jnp.asarray(np.where(is_hook, h, f), dtype=jnp.float64)

    return rod_from_shape(
        pts,
        tan,
        EI=per(ei_h, float(flagellum.EI)),
        GJ=per(ratio * ei_h, float(flagellum.GJ)),
        EA=per(float(flagellum.EA), float(flagellum.EA)),
        GA=per(float(flagellum.GA), float(flagellum.GA)),
        radius=per(float(hook.radius), float(flagellum.filament_radius)),
        ds=ds,
    )


def flick_swimmer(
    body: CellBody | None = None,
    flagellum: Flagellum | None = None,
    hook: Hook | None = None,
    fluid: Fluid | None = None,
    *,
    motor: Motor | None = None,
    hook_stiffness: AbstractHookStiffness | None = None,
    n_hook: int = 10,
    n_flagellum: int = 30,
    n_body: int = 300,
    n_sub: int | tuple | str = "per_node",
    eps_factor: float = EPS_FACTOR,
    body_eps_ratio: float = BODY_EPS_RATIO,
    gap: float = 0.0,
    contact_stiffness: float = 0.2,
    contact_width: float = CONTACT_WIDTH,
    interaction: bool = True,
) -> FlickSwimmer:
    """Build the coupled swimmer (module doc); defaults Table I, hook EI = hook.EI.

    **Arguments:** `body`, `flagellum`, `hook`, `fluid` (defaults: Table I), `motor`
    (`jaxflick.params.Motor`; torque > 0: forward run, |torque| in [1e-21, 1e-16] N m; its
    torque-speed law in Hz, `FlickSwimmer.motor_torque_at`; default: `Motor()`, the
    typical torque held constant at every speed), `hook_stiffness` (default
    `ConstantStiffness(hook.EI)`), `n_hook` (>= 10 recommended; >= 1), `n_flagellum` (>= 2),
    `n_body` (>= 50 body points), `n_sub`, `eps_factor` (the rod's centreline coupling,
    `jaxflick.rod.centreline_coupling`: "per_node" quadrature gives 1 point on the hook and
    ceil(ds / eps) on the flagellum; 1.65 filament radii matches slender-body drag,
    tests/test_flick.py),
    `body_eps_ratio` (body blob / point spacing, in (0, 2]), `gap` (body pole to hook base, m,
    in [0, L_H]), `contact_stiffness` (N/m, in [0, 100]: steric repulsion of the rod from
    itself and from the body, `contact_energy`; the default 0.2 N/m lets 200 pN (the
    motor torque over the hook radius) push a node only 1 nm into contact), `contact_width`
    (m, in [0, 2e-9]: the penalty's onset rounded over overlaps in [-w, w], `contact_ramp`;
    0: the kinked max(0, overlap)), `interaction`
    (True: the body's and the rod's flows act on each other, the full model; False: each
    moves in its own flow only, as the paper's rigid-flagellum model assumes).
    **Returns:** `FlickSwimmer`.
    """
    body = CellBody() if body is None else body
    flagellum = Flagellum() if flagellum is None else flagellum
    hook = Hook() if hook is None else hook
    fluid = Fluid() if fluid is None else fluid
    motor = Motor() if motor is None else motor
    if not isinstance(motor, Motor):
        raise ValueError(f"motor = {motor!r} is invalid: need a jaxflick.params.Motor")
    check_range("motor.torque", abs(float(motor.torque)), low=1e-21, high=1e-16, unit="N m")
    check_range("body_eps_ratio", body_eps_ratio, high=2.0)
    check_range("gap", gap, low_inclusive=True, high=float(hook.length), unit="m")
    check_range("contact_stiffness", contact_stiffness, low_inclusive=True, high=100.0, unit="N/m")
    check_range("contact_width", contact_width, low_inclusive=True, high=2e-9, unit="m")
    if not isinstance(interaction, bool):
        raise ValueError(f"interaction = {interaction!r} is invalid: it must be True or False")
    if int(n_body) < 50:
        raise ValueError(f"n_body = {n_body} is invalid: need >= 50 body points")
    hook_stiffness = ConstantStiffness(hook.EI) if hook_stiffness is None else hook_stiffness
    rod = swimmer_rod(hook, flagellum, n_hook, n_flagellum, hook_ei=hook_stiffness.initial())
    bp, _, h = mesh.ellipsoid(body.a, body.b, int(n_body), center=mesh.body_center(body, gap))
    be = jnp.full((bp.shape[0],), body_eps_ratio * h)
    a_bb = assemble(bp, be) / fluid.viscosity
    inv = jnp.linalg.inv(a_bb)
    return FlickSwimmer(
        rod=rod,
        n_hook=int(n_hook),
        coupling=centreline_coupling(rod, fluid.viscosity, eps_factor=eps_factor, n_sub=n_sub),
        body_points=bp,
        body_eps=be,
        body_inverse=0.5 * (inv + inv.T),
        viscosity=jnp.asarray(fluid.viscosity),
        motor=motor,
        hook_stiffness=hook_stiffness,
        hook_twist_ratio=jnp.asarray(float(hook.GJ) / float(hook.EI)),
        body=body,
        gap=jnp.asarray(float(gap)),
        contact_stiffness=jnp.asarray(float(contact_stiffness)),
        contact_width=jnp.asarray(float(contact_width)),
        interaction=interaction,
    )


def contact_pairs(model: FlickSwimmer):
    """Node arclengths s (N+1,), radii r (N+1,) and the (N+1, N+1) mask of node pairs that
    can touch: farther apart along the rod than pi x their larger radius (closer pairs are
    neighbours on a bent rod, not contacts)."""
    rod = model.rod
    s = jnp.concatenate([jnp.zeros(1), jnp.cumsum(rod.ds)])
    r = jnp.concatenate([rod.radius, rod.radius[-1:]])
    far = jnp.abs(s[:, None] - s[None, :]) >= jnp.pi * jnp.maximum(r[:, None], r[None, :])
    return s, r, far


def body_level(model: FlickSwimmer, x, r):
    """rho_k = |D^-1 (x_k - c)| (N+1,), D = diag(a, b, b) + r_k, c the body centre: < 1 where
    node k (radius r_k) overlaps the body."""
    body = model.body
    semi = jnp.stack([body.a + r, body.b + r, body.b + r], -1)
    return jnp.sqrt(jnp.sum(((x - mesh.body_center(body, model.gap)) / semi) ** 2, -1))


def contact_ramp(z, width):
    """The penalty's overlap measure: max(0, z) with its kink rounded over |z| < `width` (m).

    r(z) = 0 for z <= -w, z for z >= w, and 2 w (u^3 - u^4 / 2) with u = (z + w) / (2 w)
    between: r' = 3 u^2 - 2 u^3 rises smoothly from 0 to 1, so the energy r^2 has a
    continuous second derivative (the contact stiffness grows from 0 to k over 2 w instead
    of jumping to k at z = 0). Outside |z| < w it is exactly max(0, z); w = 0 gives max(0, z).
    """
    w = jnp.asarray(width, dtype=jnp.result_type(z, float))
    ws = jnp.where(w > 0, w, 1.0)
    u = jnp.clip((z + w) / (2 * ws), 0.0, 1.0)
    inner = 2 * ws * (u**3 - 0.5 * u**4)
    return jnp.where(z >= w, z, jnp.where(z <= -w, 0.0, inner))


def contact_energy(model: FlickSwimmer, x):
    """Steric penalty (J) keeping the rod out of itself and out of the body (body axes, m).

    E = k/2 [sum over the pairs of `contact_pairs` of r(r_i + r_j - d_ij)^2 + sum over
    nodes with s_k > 2 r_k (the hook's root sits in the body) of r((1 - rho_k) (b +
    r_k))^2], rho_k of `body_level`: the body inflated by the node's radius; r =
    `contact_ramp` with the model's `contact_width` w, max(0, overlap) for overlaps beyond
    w. The rounded onset keeps the right-hand side's Jacobian continuous as a contact opens
    or closes: with the kink, the stiffness k (times the nodes' mobility, ~1e9 / s) appears
    within a step that the step's Jacobian did not see, and the linearly implicit stepper
    rejects and cuts its step at every such event (benchmarks/results_flick_steps.md).
    Central pair forces, so the contact loads are internal: the swimmer stays force- and
    torque-free. Exactly zero while every gap exceeds w.
    """
    s, r, far = contact_pairs(model)
    u = x[:, None, :] - x[None, :, :]
    pair = jnp.where(far, _pair_penalty(model, u, r[:, None] + r[None, :]), 0.0)
    wall = jnp.where(s > 2 * r, _wall_penalty(model, x, r), 0.0)
    return 0.5 * jnp.sum(pair) + jnp.sum(wall)  # each pair twice in `pair`


def _pair_penalty(model, u, rsum):
    """k/2 r(rsum - |u|)^2: the term of `contact_energy` of node pairs u = x_i - x_j (..., 3)
    with radii summing to rsum (...)."""
    d = jnp.sqrt(jnp.sum(u**2, -1) + 1e-30)
    return 0.5 * model.contact_stiffness * contact_ramp(rsum - d, model.contact_width) ** 2


def _wall_penalty(model, x, r):
    """k/2 r((1 - rho) (b + r))^2: the body term of `contact_energy` of nodes x (..., 3) with
    radii r (...) (`body_level`)."""
    z = (1.0 - body_level(model, x, r)) * (model.body.b + r)
    return 0.5 * model.contact_stiffness * contact_ramp(z, model.contact_width) ** 2


def contact_forces(model: FlickSwimmer, x):
    """Contact forces (N+1, 3) on the rod nodes, -grad `contact_energy` (N)."""
    return -jax.grad(lambda xx: contact_energy(model, xx))(x)


def contact_jacobian(model: FlickSwimmer, x):
    """d `contact_forces` / dx (3 (N+1), 3 (N+1)), minus the Hessian of `contact_energy`,
    assembled from its 3 x 3 blocks instead of forward-over-reverse differentiation.

    A pair term phi(u_ij), u_ij = x_i - x_j, gives +H_ij to the blocks (i, i) and (j, j) and
    -H_ij to (i, j) and (j, i), H_ij = d^2 phi / du^2 (phi is even, H_ij = H_ji); a wall
    term of node k gives its own 3 x 3 block to (k, k). Each block is the Hessian of a scalar
    function of one 3-vector (jax.hessian, vmapped over the pairs and nodes), so the cost is
    that of a few energy evaluations, not 3 (N+1) of them.
    """
    s, r, far = contact_pairs(model)
    n = x.shape[0]
    u = x[:, None, :] - x[None, :, :]
    # pairs that cannot touch (and i = j) are evaluated at a harmless offset and masked
    u = jnp.where(far[..., None], u, jnp.array([1.0, 0.0, 0.0]))
    pair = jax.hessian(lambda ui, ri: _pair_penalty(model, ui, ri))
    h = jax.vmap(jax.vmap(pair))(u, r[:, None] + r[None, :])  # (n, n, 3, 3)
    h = jnp.where(far[..., None, None], h, 0.0)
    wall = jax.hessian(lambda xk, rk: _wall_penalty(model, xk, rk))
    hw = jnp.where((s > 2 * r)[:, None, None], jax.vmap(wall)(x, r), 0.0)  # (n, 3, 3)
    eye = jnp.eye(n)
    blocks = -h + eye[:, :, None, None] * (jnp.sum(h, 1) + hw)[:, None]  # Hessian blocks
    return -blocks.transpose(0, 2, 1, 3).reshape(3 * n, 3 * n)


def rod_body_mobility(model: FlickSwimmer, x):
    """A_rb (6n, 3 n_b): [u; w] at the rod nodes x (N+1, 3) from the body point forces
    (zero when the model has no body-rod `interaction`)."""
    if not model.interaction:
        return jnp.zeros((6 * x.shape[0], 3 * model.body_points.shape[0]), dtype=x.dtype)
    return model.coupling.point_mobility(x, model.body_points, model.body_eps)


def load_map(x):
    """P^T (6, 6n): total force and torque about the origin of node loads [g_k, m_k]."""
    return rigid_node_modes(x, jnp.zeros(3)).T


class HydroMatrices(eqx.Module):
    """G (6n, 6), M_eff (6n, 6n), the body resistance R_b (6, 6) and P^T (6, 6n) (module doc)."""

    g: jnp.ndarray
    m_eff: jnp.ndarray
    r_body: jnp.ndarray
    p_t: jnp.ndarray


def hydro_matrices(model: FlickSwimmer, x) -> HydroMatrices:
    """The matrices of the coupled mobility at rod nodes x (N+1, 3) (m, body axes)."""
    k = rigid_modes(model.body_points, jnp.zeros(3))  # (3 n_b, 6)
    a_rb = rod_body_mobility(model, x)
    binv_k = model.body_inverse @ k
    c = model.body_inverse @ a_rb.T  # (3 n_b, 6n)
    m_eff = model.coupling.mobility(x, None) - a_rb @ c
    return HydroMatrices(
        g=a_rb @ binv_k,
        m_eff=0.5 * (m_eff + m_eff.T),
        r_body=k.T @ binv_k,
        p_t=load_map(x),
    )


def full_mobility(model: FlickSwimmer, x):
    """The whole symmetric mobility (3 n_b + 6n) of body points and rod nodes (for checks)."""
    a_bb = assemble(model.body_points, model.body_eps) / model.viscosity
    a_rb = rod_body_mobility(model, x)
    a_rr = model.coupling.mobility(x, None)
    return jnp.block([[a_bb, a_rb.T], [a_rb, a_rr]])
