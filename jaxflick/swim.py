"""Rigid flagellum on a flexible hook: instantaneous swimming velocities and orientation dynamics.

Paper §II.C, Eqs 6-8 (Jabbarzadeh & Fu; docs/references.md). A rigid cell body (6 x 6
resistance R_c about the attachment point, body frame) and a rigid helical flagellum (6 x 6 R_f
about the same point, in its own frame) are joined at the origin by a hook of neglected
length. Body axis x, body on the -x side, flagellum along +x at rest.

State: the flagellum's orientation relative to the body, a unit quaternion q (the rotation Q
with Q e_x = r, the flagellum axis in the body frame). The paper's polar angles (theta, phi) are
singular on the axis, where the orbits live; they are computed for output only.

At each instant (Eq 6): theta = angle(r, x), M_app = |M_M| theta / alpha_theta and the hook
torque on the body is M_c = M_M x + M_app n, n = unit(x x r) rotated by -phi_M about x, where
phi_M = sgn(M_M) (alpha_phi m + beta_phi), m = M_app / |M_M| (Eq 5). This sense of rotation is
derived from the hook solution (it is the inverse of the hook map: see `LinearHook`), and is
tested against the exact inverse. R_f is rotated into the body frame,
R_f(body) = diag(Q, Q) R_f diag(Q, Q)^T (the helix is not axisymmetric: its spin phase sits in
Q), and the 12 x 12 system of Eq 7 is solved for (V, Omega_c, Omega_f, F_c). The flagellum
moves by the relative angular velocity Omega = Omega_f - Omega_c: dQ/dt = [Omega]_x Q.

Resistance convention: [F; T] = R [U; Omega] with F, T exerted on the fluid (R positive
definite); F_c, M_c are the hook's force and torque on the body (Eq 7).

Internally everything is nondimensional: length unit `Swimmer.length_unit` (1 um), torque unit
|M_M| and time unit tau = R_f[3, 3] / |M_M| (one revolution ~ 2 pi tau); results are in SI.
At fixed k_h the dynamics are linear in M_M, which only sets tau.
"""

from __future__ import annotations

import abc
import math
from typing import NamedTuple

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._validate import check_finite, check_range, check_shape, is_concrete
from .geometry import qmat, qmul
from .params import Motor

__all__ = [
    "AbstractHookModel",
    "ExactHook",
    "LinearHook",
    "Swimmer",
    "Trajectory",
    "Velocities",
    "PrecessingWindow",
    "precessing_window",
    "axis_angles",
    "quaternion_from_axis",
    "quaternion_to_matrix",
    "simulate",
    "velocities",
]

_EX = jnp.array([1.0, 0.0, 0.0])


# ----------------------------------------------------------------------------- rotations
def quaternion_to_matrix(q):
    """Rotation matrix (3, 3) of quaternion q (4,) = (w, x, y, z) (`geometry.qmat`; q / |q|)."""
    return qmat(q)


def _safe_norm(v, tiny=1e-300):
    """|v| with a finite gradient at v = 0 (where-then-sqrt-then-where)."""
    n2 = v @ v
    ok = n2 > tiny
    return jnp.where(ok, jnp.sqrt(jnp.where(ok, n2, 1.0)), 0.0)


def quaternion_from_axis(r, spin=0.0):
    """Unit quaternion of Q = A(r) Rot_x(spin): A the minimal rotation taking e_x to r.

    **Arguments:** `r` (3,) flagellum axis (normalized here, r != -e_x), `spin` the rotation
    about the flagellum's own axis applied first (rad).
    **Returns:** (4,) quaternion (w, x, y, z). Regular at r = e_x.
    """
    r = r / jnp.sqrt(r @ r)
    qa = jnp.array([1.0 + r[0], 0.0, -r[2], r[1]])
    qa = qa / jnp.sqrt(qa @ qa)
    qs = jnp.array([jnp.cos(spin / 2), jnp.sin(spin / 2), 0.0, 0.0])
    return qmul(qa, qs)


def axis_angles(r):
    """Paper polar angles (theta, phi) of axis r (..., 3).

    r = (cos th, sin th cos ph, sin th sin ph).

    For output only: phi is undefined on the axis (returned as atan2(0, 0) = 0 there).
    """
    rho = jnp.sqrt(r[..., 1] ** 2 + r[..., 2] ** 2)
    return jnp.arctan2(rho, r[..., 0]), jnp.arctan2(r[..., 2], r[..., 1])


# ----------------------------------------------------------------------------- hook models
class AbstractHookModel(eqx.Module):
    """Hook response: the perpendicular torque on the body that holds the flagellum at axis r.

    `prepare(k_h)` does the once-per-stiffness work (e.g. the linear fit) outside the time
    loop; `perpendicular_torque(prepared, r, motor_sign)` is evaluated at every instant.
    """

    @abc.abstractmethod
    def prepare(self, k_h):
        """Stiffness-dependent data (a pytree) for `perpendicular_torque`."""

    @abc.abstractmethod
    def perpendicular_torque(self, prepared, r, motor_sign):
        """Perpendicular hook torque on the body, (3,) with zero x-part, in units of |M_M|.

        **Arguments:** `prepared` = `prepare(k_h)` (k_h = EI/(|M_M| L_H)), `r` (3,) unit
        flagellum axis (body frame), `motor_sign` = sgn(M_M) (+-1).
        """


class LinearHook(AbstractHookModel):
    """Linearized hook of paper Eqs 4-6.

    theta = alpha_theta m, phi = sgn(M_M)(alpha_phi m + beta_phi).

    `coefficients` picks alpha_theta, alpha_phi, beta_phi as functions of k_h:
    `"ours"` = `jaxflick.hook.linear_response(k_h, m_max)` (fit of our Kirchhoff solution),
    `"paper"` = `jaxflick.hook.paper_coefficients(k_h)` (Eq A1),
    `"tangent"` = the exact m -> 0 derivative of the F = 0, GJ = EI hook map,
    alpha_theta = 2 sin(1/(2 k_h)), alpha_phi = 0, beta_phi = 1/(2 k_h) (docs/references.md).

    Inverting Eqs 4-5 (Eq 6): m = theta/alpha_theta, torque direction n = Rot_x(-phi_M) unit(x x r).
    Derivation of the sense: a torque m z on the body bends the hook end to azimuth phi_M
    measured from y = z x x, i.e. unit(r_perp) = Rot_x(phi_M) (n x x); hence
    n = x x Rot_x(-phi_M) unit(r_perp) = Rot_x(-phi_M) unit(x x r). With M_M < 0, phi_M < 0.
    `reverse_phi=True` rotates by +phi_M instead: inconsistent with the hook solution, offered
    only to show how much the precession amplitude depends on this sense (docs/references.md).
    """

    coefficients: str = eqx.field(static=True, default="ours")
    m_max: float = eqx.field(static=True, default=0.5)
    reverse_phi: bool = eqx.field(static=True, default=False)

    def __check_init__(self):
        if self.coefficients not in ("ours", "paper", "tangent"):
            raise ValueError(
                f"LinearHook.coefficients = {self.coefficients!r} is invalid: it must be one of "
                "'ours', 'paper', 'tangent'"
            )
        check_range("LinearHook.m_max", self.m_max, low=0.0, high=10.0)

    def linear_coefficients(self, k_h):
        """(alpha_theta, alpha_phi, beta_phi) at stiffness k_h (paper Eqs 4-5)."""
        if self.coefficients == "tangent":
            return 2 * jnp.sin(0.5 / k_h), jnp.zeros_like(k_h), 0.5 / k_h
        from . import hook

        if self.coefficients == "paper":
            return hook.paper_coefficients(k_h)
        return hook.linear_response(k_h, m_max=self.m_max)

    def prepare(self, k_h):
        return tuple(jnp.asarray(c, float) for c in self.linear_coefficients(k_h))

    def perpendicular_torque(self, prepared, r, motor_sign):
        a_th, a_ph, b_ph = prepared
        xr = jnp.cross(_EX, r)  # (0, -r_z, r_y), |x x r| = sin(theta)
        s = _safe_norm(xr)
        theta = jnp.arctan2(s, r[0])
        # theta / sin(theta), regular at the axis
        small = s < 1e-6
        ratio = jnp.where(small, 1.0 + s**2 / 6, theta / jnp.where(small, 1.0, s))
        m = theta / a_th
        phi_m = motor_sign * (a_ph * m + b_ph) * (-1.0 if self.reverse_phi else 1.0)
        c, sn = jnp.cos(-phi_m), jnp.sin(-phi_m)
        rot = jnp.array([[1.0, 0.0, 0.0], [0.0, c, -sn], [0.0, sn, c]])
        return rot @ (xr * ratio / a_th)


class ExactHook(AbstractHookModel):
    """Exact hook map for F = 0, GJ = EI (valid at any deflection), via
    `jaxflick.hook.exact_bending_torque(k_h, r, motor_sign)`: the perpendicular torque with
    exp([M_0 L_H/EI]_x) x = r (docs/references.md, "Pitfalls")."""

    def prepare(self, k_h):
        return jnp.asarray(k_h, float)

    def perpendicular_torque(self, prepared, r, motor_sign):
        from . import hook

        m = jnp.asarray(hook.exact_bending_torque(prepared, r, motor_sign))
        if m.shape == (2,):
            m = jnp.concatenate([jnp.zeros(1, m.dtype), m])
        return m.at[0].set(0.0)


# ----------------------------------------------------------------------------- swimmer
class Swimmer(eqx.Module):
    """A rigid body + rigid flagellum swimmer joined by a hook (paper §II.C).

    **Fields:** `body_resistance` (6, 6) R_c about the attachment point, body frame, SI;
    `flagellum_resistance` (6, 6) R_f about the attachment point, flagellum frame, SI;
    `tip` (3,) flagellum centreline end point in the flagellum frame (m; output only);
    `motor` (`params.Motor`, a forward run: torque > 0; its torque-speed law is not used by
    this constant-torque model); `hook_model` (`LinearHook()` by default); `length_unit`
    (static, m) for the internal scaling. All arrays are pytree leaves, so gradients flow
    through the resistance matrices. `motor_torque` is the signed M_M = -motor.torque along x
    (params.Motor's sign convention).
    """

    body_resistance: jnp.ndarray = eqx.field(converter=jnp.asarray)
    flagellum_resistance: jnp.ndarray = eqx.field(converter=jnp.asarray)
    tip: jnp.ndarray = eqx.field(converter=jnp.asarray, default=(4.0e-6, 0.0, 0.0))
    motor: Motor = Motor()
    hook_model: AbstractHookModel = LinearHook()
    length_unit: float = eqx.field(static=True, default=1e-6)

    def __check_init__(self):
        check_shape("Swimmer.body_resistance", self.body_resistance, (6, 6))
        check_shape("Swimmer.flagellum_resistance", self.flagellum_resistance, (6, 6))
        check_shape("Swimmer.tip", self.tip, (3,))
        check_finite("Swimmer.body_resistance", self.body_resistance)
        check_finite("Swimmer.flagellum_resistance", self.flagellum_resistance)
        if not isinstance(self.motor, Motor):
            raise ValueError(f"Swimmer.motor = {self.motor!r} is invalid: it must be a Motor")
        check_range("Swimmer.motor.torque (a forward run)", self.motor.torque, unit="N m")
        for name in ("body_resistance", "flagellum_resistance"):
            R = getattr(self, name)
            if is_concrete(R):
                d = jnp.diag(R)
                if not bool(jnp.all(d > 0)):
                    raise ValueError(
                        f"Swimmer.{name} has diagonal {list(map(float, d))}; all entries must "
                        "be > 0 (resistance [F; T] = R [U; Omega] with F, T on the fluid)"
                    )

    @property
    def motor_torque(self):
        """M_M = -motor.torque (N m): the motor's torque on the body along x (< 0 forward)."""
        return self.motor.hook_torque_x

    @classmethod
    def from_params(
        cls,
        body,
        flagellum,
        fluid,
        hook_model: AbstractHookModel | None = None,
        *,
        motor: Motor | None = None,
        body_method: str = "stokeslet",
        flagellum_method: str = "stokeslet",
        body_kwargs: dict | None = None,
        flagellum_kwargs: dict | None = None,
        n_tip: int = 200,
    ) -> Swimmer:
        """Build a Swimmer from Table I parameters with `jaxflick.stokes` resistance matrices.

        **Arguments:** `body` (`params.CellBody`), `flagellum` (`params.Flagellum`), `fluid`
        (`params.Fluid`), `hook_model` (default `LinearHook()`), `motor` (default `Motor()`),
        `body_method` ("stokeslet": `stokes.body_resistance`; "spheroid": the closed form
        `stokes.spheroid_resistance`; both about the pole, gap 0 unless `body_kwargs` says),
        `flagellum_method` ("stokeslet": `stokes.flagellum_resistance`; "rft":
        `rft.centreline_resistance` with the filament's spin drag), keyword dicts passed on to the
        resistance functions, `n_tip` points of `geometry.helix_centreline` (for the tip only).
        """
        from . import geometry, rft, stokes

        if body_method not in ("stokeslet", "spheroid"):
            raise ValueError(
                f"body_method = {body_method!r} is invalid: it must be 'stokeslet' or 'spheroid'"
            )
        if flagellum_method not in ("stokeslet", "rft"):
            raise ValueError(
                f"flagellum_method = {flagellum_method!r} is invalid: it must be 'stokeslet' "
                "or 'rft'"
            )
        # The paper neglects the hook length: the flagellum is attached at the pole (gap 0).
        bk = {"gap": 0.0, **(body_kwargs or {})}
        if body_method == "spheroid":
            Rc = stokes.spheroid_resistance(body, fluid, **bk)
        else:
            Rc = stokes.body_resistance(body, fluid, **bk)
        if flagellum_method == "rft":
            Rf = rft.centreline_resistance(
                flagellum, fluid, spin_drag=True, **(flagellum_kwargs or {})
            )
        else:
            Rf = stokes.flagellum_resistance(flagellum, fluid, **(flagellum_kwargs or {}))
        tip = geometry.helix_centreline(flagellum, n_tip)[0][-1]
        return cls(
            body_resistance=Rc,
            flagellum_resistance=Rf,
            tip=tip,
            motor=Motor() if motor is None else motor,
            hook_model=LinearHook() if hook_model is None else hook_model,
        )

    # ---- internal scaling
    def _scaled(self):
        """(R_c, R_f, tau): nondimensional matrices (length unit, torque |M_M|, time tau)."""
        ell = self.length_unit
        S = jnp.array([ell, ell, ell, 1.0, 1.0, 1.0])
        D = self.flagellum_resistance[3, 3]
        scale = S[:, None] * S[None, :] / D
        tau = D / jnp.abs(self.motor_torque)
        return self.body_resistance * scale, self.flagellum_resistance * scale, tau


def _solve_eq7(Rc, Rf, Q, Mc):
    """Solve Eq 7 (nondimensional) for x = (V, Omega_c, Omega_f, F_c), body frame."""
    Z = jnp.zeros((3, 3))
    I3 = jnp.eye(3)
    QQ = jnp.block([[Q, Z], [Z, Q]])
    Rfb = QQ @ Rf @ QQ.T
    A = jnp.block(
        [
            [Rc[:3, :3], Rc[:3, 3:], Z, -I3],
            [Rc[3:, :3], Rc[3:, 3:], Z, Z],
            [Rfb[:3, :3], Z, Rfb[:3, 3:], I3],
            [Rfb[3:, :3], Z, Rfb[3:, 3:], Z],
        ]
    )
    b = jnp.concatenate([jnp.zeros(3), Mc, jnp.zeros(3), -Mc])
    x = jnp.linalg.solve(A, b)
    return x[0:3], x[3:6], x[6:9], x[9:12]


def _rates(sw: Swimmer, Rc, Rf, hk, q):
    """Nondimensional (V, Omega_c, Omega_f, F_c, M_c) at orientation q; hk = prepare(k_h)."""
    Q = quaternion_to_matrix(q)
    r = Q[:, 0]
    sgn = jnp.sign(sw.motor_torque)
    Mc = sgn * _EX + sw.hook_model.perpendicular_torque(hk, r, sgn)
    V, Oc, Of, Fc = _solve_eq7(Rc, Rf, Q, Mc)
    return V, Oc, Of, Fc, Mc


class Velocities(eqx.Module):
    """Instantaneous solution of Eq 7, body frame, SI: attachment-point velocity `V` (m/s),
    body and flagellum angular velocities `omega_body`, `omega_flagellum` (rad/s), hook force
    `hook_force` (N) and torque `hook_torque` (N m) on the body."""

    V: jnp.ndarray
    omega_body: jnp.ndarray
    omega_flagellum: jnp.ndarray
    hook_force: jnp.ndarray
    hook_torque: jnp.ndarray


def velocities(swimmer: Swimmer, k_h, q) -> Velocities:
    """Swimming velocities at one flagellum orientation (paper Eqs 6-7).

    **Arguments:** `swimmer`, `k_h` (scalar), `q` (4,) quaternion of the flagellum orientation
    relative to the body (`quaternion_from_axis`).
    **Returns:** `Velocities` (each (3,), SI, body frame).
    """
    return _velocities_jit(swimmer, jnp.asarray(k_h, float), jnp.asarray(q, float))


@eqx.filter_jit
def _velocities_jit(swimmer, k_h, q):
    Rc, Rf, tau = swimmer._scaled()
    V, Oc, Of, Fc, Mc = _rates(swimmer, Rc, Rf, swimmer.hook_model.prepare(k_h), q)
    ell, M = swimmer.length_unit, jnp.abs(swimmer.motor_torque)
    return Velocities(V * ell / tau, Oc / tau, Of / tau, Fc * M / ell, Mc * M)


def _time_field(sw, Rc, Rf, hk):
    def f(t, y, args):
        del t, args
        q, b = y["q"], y["b"]
        V, Oc, Of, _, _ = _rates(sw, Rc, Rf, hk, q)
        Om = Of - Oc
        dq = 0.5 * qmul(jnp.concatenate([jnp.zeros(1), Om]), q)
        db = 0.5 * qmul(b, jnp.concatenate([jnp.zeros(1), Oc]))
        B = quaternion_to_matrix(b)
        return {"q": dq, "b": db, "x": B @ V}

    return f


class Trajectory(eqx.Module):
    """Output of `simulate` (n samples; SI units; body frame unless stated).

    `t` (n,) s; `q` (n, 4) flagellum orientation; `r` (n, 3) flagellum axis; `theta`, `phi` (n,)
    paper angles (output only); `tip` (n, 3) flagellum end point relative to the body (m);
    `V` (n, 3) attachment-point velocity (m/s); `body_q` (n, 4) body orientation in the lab;
    `position` (n, 3) attachment point in the lab (m); `V_lab` (n, 3) m/s;
    `spin_phase` (n,) unwrapped azimuth of the flagellum's material y axis about the body axis;
    `revolution_time` estimated period of one revolution (s); `success` (bool) False when
    the integration stopped early (only with `throw=False`; samples after the stop are inf).
    """

    t: jnp.ndarray
    q: jnp.ndarray
    r: jnp.ndarray
    theta: jnp.ndarray
    phi: jnp.ndarray
    tip: jnp.ndarray
    V: jnp.ndarray
    body_q: jnp.ndarray
    position: jnp.ndarray
    V_lab: jnp.ndarray
    spin_phase: jnp.ndarray
    revolution_time: jnp.ndarray
    success: jnp.ndarray


def _aligned_revolution(sw, Rc, Rf):
    """Nondimensional period 2 pi / Omega_x of the aligned (r = x) configuration."""
    _, Oc, Of, _ = _solve_eq7(Rc, Rf, jnp.eye(3), jnp.sign(sw.motor_torque) * _EX)
    return 2 * jnp.pi / (Of[0] - Oc[0])


def simulate(
    swimmer: Swimmer,
    k_h,
    n_revolutions: float = 20.0,
    *,
    q0=None,
    samples_per_revolution: int = 32,
    rtol: float = 1e-9,
    atol: float = 1e-9,
    max_steps: int | None = None,
    throw: bool = True,
) -> Trajectory:
    """Time evolution of the swimmer (Tsit5, adaptive, diffrax) from orientation `q0`.

    **Arguments:** `swimmer`, `k_h` (scalar; vmappable), `n_revolutions` (static: duration in
    units of the aligned revolution period 2 pi / Omega_x(r = x)), `q0` (4,) initial flagellum
    orientation (default: along x, as in paper Fig 3), `samples_per_revolution` (static),
    `rtol`, `atol` (step control), `max_steps` (default 400 per revolution), `throw`
    (False: return with `success = False` instead of raising when max_steps is reached).
    **Returns:** `Trajectory` with n = n_revolutions * samples_per_revolution + 1 samples.
    Paper Eqs 6-8; the orientation is integrated as a quaternion (no polar-angle singularity).
    """
    check_range("n_revolutions", n_revolutions, low=0.0)
    if int(samples_per_revolution) < 2:
        raise ValueError(
            f"samples_per_revolution = {samples_per_revolution!r} is invalid: it must be >= 2"
        )
    q0 = jnp.array([1.0, 0.0, 0.0, 0.0]) if q0 is None else jnp.asarray(q0, float)
    check_shape("q0", q0, (4,))
    return _simulate_jit(
        swimmer,
        jnp.asarray(k_h, float),
        q0,
        float(n_revolutions),
        int(samples_per_revolution),
        float(rtol),
        float(atol),
        max_steps,
        bool(throw),
    )


@eqx.filter_jit
def _simulate_jit(
    swimmer, k_h, q0, n_revolutions, samples_per_revolution, rtol, atol, max_steps, throw
):
    hk = swimmer.hook_model.prepare(k_h)
    Rc, Rf, tau = swimmer._scaled()
    T = _aligned_revolution(swimmer, Rc, Rf)
    n = int(round(n_revolutions * samples_per_revolution)) + 1
    t1 = n_revolutions * T
    ts = jnp.linspace(0.0, 1.0, n) * t1
    y0 = {"q": q0, "b": jnp.array([1.0, 0.0, 0.0, 0.0]), "x": jnp.zeros(3)}
    ms = max_steps if max_steps is not None else int(400 * max(n_revolutions, 1)) + 100
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(_time_field(swimmer, Rc, Rf, hk)),
        diffrax.Tsit5(),
        0.0,
        t1,
        T / 32,
        y0,
        saveat=diffrax.SaveAt(ts=ts),
        stepsize_controller=diffrax.PIDController(rtol=rtol, atol=atol),
        max_steps=ms,
        throw=throw,
    )
    qs = sol.ys["q"]
    qs = qs / jnp.linalg.norm(qs, axis=-1, keepdims=True)
    Qs = jax.vmap(quaternion_to_matrix)(qs)
    r = Qs[:, :, 0]
    theta, phi = axis_angles(r)
    ell = swimmer.length_unit
    V, Oc, Of, Fc, Mc = jax.vmap(lambda q: _rates(swimmer, Rc, Rf, hk, q))(qs)
    del Oc, Of, Fc, Mc
    bq = sol.ys["b"] / jnp.linalg.norm(sol.ys["b"], axis=-1, keepdims=True)
    Bs = jax.vmap(quaternion_to_matrix)(bq)
    u = Qs[:, :, 1]
    spin = jnp.unwrap(jnp.arctan2(u[:, 2], u[:, 1]))
    return Trajectory(
        t=ts * tau,
        q=qs,
        r=r,
        theta=theta,
        phi=phi,
        tip=Qs @ swimmer.tip,
        V=V * ell / tau,
        body_q=bq,
        position=sol.ys["x"] * ell,
        V_lab=jnp.einsum("nij,nj->ni", Bs, V) * ell / tau,
        spin_phase=spin,
        revolution_time=T * tau,
        success=sol.result == diffrax.RESULTS.successful,
    )


class PrecessingWindow(NamedTuple):
    """The rigid swimmer's base motion up to the end of its precession window
    (`precessing_window`); NumPy arrays, SI, lab frame.

    **Attributes:** `t` (T,) s; `position` (T, 3) attachment point (m); `orientation` (T, 4)
    flagellum orientation in the lab (quaternion body_q q); `precession_half_period` (s,
    pi / |azimuth rate|; inf without precession); `revolution_time` (s); `theta_deg` (T,)
    flagellum angle to the body axis (deg).
    """

    t: np.ndarray
    position: np.ndarray
    orientation: np.ndarray
    precession_half_period: float
    revolution_time: float
    theta_deg: np.ndarray


def precessing_window(
    swimmer: Swimmer,
    k_h,
    n_revolutions: float,
    *,
    samples_per_revolution: int = 64,
    theta_ref_deg: float = 55.0,
    fit_revs: int = 20,
) -> PrecessingWindow:
    """Rigid-swimmer trajectory from the aligned start up to the precession window's end,
    with the precession rate fitted over its last revolutions (the prescribed base motion of
    the flexible-flagellum runs, paper §III.B).

    **Arguments:** `swimmer`, `k_h`, `n_revolutions` (length of the run, as `simulate`),
    `samples_per_revolution`, `theta_ref_deg` (the window ends at the first sample with
    theta >= this; the whole run if never reached), `fit_revs` (revolutions before the end
    over which the azimuth rate is fitted by least squares).

    **Returns:** `PrecessingWindow`, truncated at the window end.

    **Raises:** `RuntimeError` when `simulate` stops early (step limit).
    """
    tr = simulate(
        swimmer,
        k_h,
        float(n_revolutions),
        samples_per_revolution=samples_per_revolution,
        throw=False,
    )
    if not bool(tr.success):
        raise RuntimeError(f"swim.simulate stopped early at k_H = {k_h}")
    spr = samples_per_revolution
    t = np.asarray(tr.t)
    r = np.asarray(tr.r)
    theta = np.degrees(np.asarray(tr.theta))
    above = np.nonzero(theta >= theta_ref_deg)[0]
    end = int(above[0]) + 1 if above.size else len(t)
    fit = slice(max(0, end - int(fit_revs * spr)), end)
    az = np.unwrap(np.arctan2(r[fit, 2], r[fit, 1]))
    rate = abs(np.polyfit(t[fit], az, 1)[0])
    half = math.pi / rate if rate > 0 else math.inf
    qlab = np.asarray(qmul(jnp.asarray(tr.body_q), jnp.asarray(tr.q)))  # one vectorized call
    return PrecessingWindow(
        t[:end],
        np.asarray(tr.position)[:end],
        qlab[:end],
        half,
        float(tr.revolution_time),
        theta[:end],
    )
