"""The rigid-flagellum swimmer and its instantaneous velocities (paper Eqs 6-7)."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

from .._validate import check_finite, check_range, check_shape, is_concrete
from ..params import Motor
from ._hooks import AbstractHookModel, LinearHook, quaternion_to_matrix

EX = jnp.array([1.0, 0.0, 0.0])


class Swimmer(eqx.Module):
    """A rigid body + rigid flagellum swimmer joined by a hook (paper §II.C).

    **Fields:** `body_resistance` (6, 6) R_c about the attachment point, body frame, SI;
    `flagellum_resistance` (6, 6) R_f about the attachment point, flagellum frame, SI;
    `tip` (3,) flagellum centreline end point in the flagellum frame (m; output only);
    `motor` (`params.Motor`, a forward run: torque > 0; its torque-speed law is not used by
    this constant-torque model); `hook_model` (`LinearHook()` by default); `length_unit`
    (static, m) for the internal scaling. All arrays are pytree leaves, so gradients flow
    through the resistance matrices. `hook_torque_x` is the signed M_M = -motor.torque along
    x (params.Motor's sign convention).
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
    def hook_torque_x(self):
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
        from .. import geometry, rft, stokes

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
        tau = D / jnp.abs(self.hook_torque_x)
        return self.body_resistance * scale, self.flagellum_resistance * scale, tau


def solve_eq7(Rc, Rf, Q, Mc):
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


def eq7_rates(sw: Swimmer, Rc, Rf, hk, q):
    """Eqs 6-7 at flagellum orientation q, nondimensional (`Swimmer._scaled` units).

    **Arguments:** `sw`, `Rc`, `Rf` (scaled 6 x 6 resistances), `hk` (= the hook model's
    `prepare(k_h)`), `q` (4,) orientation quaternion.
    **Returns:** (V, Omega_c, Omega_f, F_c, M_c), body frame.
    """
    Q = quaternion_to_matrix(q)
    r = Q[:, 0]
    sgn = jnp.sign(sw.hook_torque_x)
    Mc = sgn * EX + sw.hook_model.perpendicular_torque(hk, r, sgn)
    V, Oc, Of, Fc = solve_eq7(Rc, Rf, Q, Mc)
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
    V, Oc, Of, Fc, Mc = eq7_rates(swimmer, Rc, Rf, swimmer.hook_model.prepare(k_h), q)
    ell, M = swimmer.length_unit, jnp.abs(swimmer.hook_torque_x)
    return Velocities(V * ell / tau, Oc / tau, Of / tau, Fc * M / ell, Mc * M)
