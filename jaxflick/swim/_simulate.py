"""Orientation dynamics of the rigid-flagellum swimmer (paper Eq 8) and its precession window."""

from __future__ import annotations

import math
from typing import NamedTuple

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._validate import check_range, check_shape
from ..geometry import qmul
from ._hooks import axis_angles, quaternion_to_matrix
from ._swimmer import EX, Swimmer, eq7_rates, solve_eq7

#: reasons of `Trajectory.result` (index = code)
SIMULATE_RESULTS = (
    "successful",
    "the integration stopped early (max_steps reached or a failed step)",
)


def _time_field(sw, Rc, Rf, hk):
    def f(t, y, args):
        del t, args
        q, b = y["q"], y["b"]
        V, Oc, Of, _, _ = eq7_rates(sw, Rc, Rf, hk, q)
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
    `revolution_time` estimated period of one revolution (s); `result` (int code indexing
    `SIMULATE_RESULTS`, 0: successful; nonzero only with `throw=False`, samples after the
    stop are inf) and `success` (= result == 0).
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
    result: jnp.ndarray

    @property
    def success(self):
        return self.result == 0


def _aligned_revolution(sw, Rc, Rf):
    """Nondimensional period 2 pi / Omega_x of the aligned (r = x) configuration."""
    _, Oc, Of, _ = solve_eq7(Rc, Rf, jnp.eye(3), jnp.sign(sw.hook_torque_x) * EX)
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
    (False: return with the failure's code in `result` instead of raising).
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
    V, Oc, Of, Fc, Mc = jax.vmap(lambda q: eq7_rates(swimmer, Rc, Rf, hk, q))(qs)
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
        result=jnp.where(sol.result == diffrax.RESULTS.successful, 0, 1),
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
        raise RuntimeError(f"swim.simulate at k_H = {k_h}: {SIMULATE_RESULTS[int(tr.result)]}")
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
