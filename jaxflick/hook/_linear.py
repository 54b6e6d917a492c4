"""Linearized hook response (paper Eqs 4-5, Appendix A, Eq A1).

theta_M = alpha_theta |m|,  phi_M = [alpha_phi |m| + beta_phi] sgn(M_M), m = M_app/M_M,
with the coefficients fitted by least squares to the Kirchhoff-rod angles (Eq 3, F_0 = 0,
GJ = EI) over m in [0, m_max] at each k_h, as in Appendix A.

Fit forms (`fit=`):
- "anchored" (default): theta through the origin (alpha_theta = sum m theta / sum m^2);
  phi through its own m = 0 value (beta_phi = phi(0+), the limit computed by `end_angles`;
  alpha_phi = sum m (phi - beta_phi) / sum m^2). phi is even in m, so this is the form that
  reproduces Eq A1's beta_phi = 0.5/k_h (docs/references.md, "Hook").
- "free": theta through the origin as above; phi by an unconstrained least-squares line
  (free intercept = beta_phi). It underestimates beta_phi (about 10% at 1/k_h = 3).
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp

from .._validate import check_range
from ._checks import check_k_h, check_n_steps
from ._rod import _end_tangents, _integrate, _rhs, _state_from_moment, angles_from_direction

FITS = ("anchored", "free")


def _ode_angles(k_h, ms, n_steps):
    """ODE angles at ms (ms[0] = 0, where phi is its m -> 0+ limit; others m > 0)."""
    zero3 = jnp.zeros(3)
    one = jnp.asarray(1.0)

    def plain(m):
        M0 = jnp.stack([one, jnp.zeros_like(m), m]) / k_h
        D, _, _ = _integrate(
            _rhs, _state_from_moment(M0, one), (zero3, one), "rk4", n_steps, 1e-10, 1e-12
        )
        return angles_from_direction(D[-1, 2])

    # Only the m = 0 point needs the (costlier) sensitivity integration for phi's limit.
    d3, dd3 = _end_tangents(k_h, ms[0], zero3, one, one, n_steps, "rk4", 1e-10, 1e-12)
    t0, p0 = angles_from_direction(d3, dd3)
    t, p = jax.vmap(plain)(ms[1:])
    return jnp.concatenate([t0[None], t]), jnp.concatenate([p0[None], p])


def _fit_one(k_h, m_max, n_fit, fit, n_steps):
    ms = jnp.linspace(0.0, 1.0, n_fit) * m_max
    theta, phi = _ode_angles(k_h, ms, n_steps)
    smm = jnp.sum(ms * ms)
    a_theta = jnp.sum(ms * theta) / smm
    if fit == "anchored":
        b_phi = phi[0]
        a_phi = jnp.sum(ms * (phi - b_phi)) / smm
    else:
        mbar, pbar = jnp.mean(ms), jnp.mean(phi)
        a_phi = jnp.sum((ms - mbar) * (phi - pbar)) / jnp.sum((ms - mbar) ** 2)
        b_phi = pbar - a_phi * mbar
    return (a_theta, a_phi, b_phi), (ms, theta, phi)


@functools.partial(jax.jit, static_argnames=("n_fit", "fit", "n_steps", "with_data"))
def _linear_jit(k_h, m_max, *, n_fit, fit, n_steps, with_data):
    shape = jnp.broadcast_shapes(k_h.shape, m_max.shape)
    k = jnp.broadcast_to(k_h, shape).reshape(-1)
    mm = jnp.broadcast_to(m_max, shape).reshape(-1)
    coef, data = jax.vmap(lambda a, b: _fit_one(a, b, n_fit, fit, n_steps))(k, mm)
    out = (coef, data) if with_data else coef
    return jax.tree_util.tree_map(lambda x: x.reshape(shape + x.shape[1:]), out)


def _check(k_h, m_max, n_fit, fit, n_steps):
    check_k_h(k_h)
    check_range("m_max", m_max, low=0.0)
    check_n_steps(n_fit, "n_fit")
    if n_fit < 3:
        raise ValueError(f"n_fit = {n_fit!r} is invalid: it must be an integer >= 3")
    if fit not in FITS:
        raise ValueError(f"fit = {fit!r} is invalid: it must be one of {FITS}")
    check_n_steps(n_steps)


def linear_response(k_h, m_max=0.5, n_fit: int = 21, *, fit: str = "anchored", n_steps: int = 512):
    """Coefficients (alpha_theta, alpha_phi, beta_phi) of Eqs 4-5, fitted the paper's way.

    Integrates Eq 3 (F_0 = 0, GJ = EI, motor_sign = +1) at `n_fit` equally spaced
    m = M_app/M_M in [0, m_max] and fits least-squares lines (Appendix A); `fit` chooses
    "anchored" (default) or "free" (see module docstring). Jit-compiled; `k_h` may be an
    array (broadcast; jax.vmap also works); differentiable in `k_h`.

    **Arguments:** `k_h` > 0 (scalar or array), `m_max` > 0, `n_fit` >= 3 (static),
    `fit` in ("anchored", "free"), `n_steps` RK4 steps per solve (static).

    **Returns:** `(alpha_theta, alpha_phi, beta_phi)`, each of the shape of `k_h` (rad).
    """
    _check(k_h, m_max, n_fit, fit, n_steps)
    k_h, m_max = (jnp.asarray(a, dtype=jnp.float64) for a in (k_h, m_max))
    return _linear_jit(k_h, m_max, n_fit=n_fit, fit=fit, n_steps=n_steps, with_data=False)


def linear_fit_data(k_h, m_max=0.5, n_fit: int = 21, *, fit: str = "anchored", n_steps: int = 512):
    """`linear_response` plus the data it was fitted to and the fit errors (Fig 6).

    **Returns:** dict with `coefficients` (alpha_theta, alpha_phi, beta_phi), `m` (..., n_fit),
    `theta`, `phi` (..., n_fit) ODE angles, `theta_fit`, `phi_fit` (..., n_fit) the lines,
    and `theta_err`, `phi_err` (...): max over m in (0, m_max] of |fit - ODE| / |ODE|
    (relative error; theta's m = 0 point, where both vanish, is excluded).
    """
    _check(k_h, m_max, n_fit, fit, n_steps)
    k_h, m_max = (jnp.asarray(a, dtype=jnp.float64) for a in (k_h, m_max))
    (a_t, a_p, b_p), (ms, theta, phi) = _linear_jit(
        k_h, m_max, n_fit=n_fit, fit=fit, n_steps=n_steps, with_data=True
    )
    theta_fit = a_t[..., None] * ms
    phi_fit = a_p[..., None] * ms + b_p[..., None]
    theta_err = jnp.max(jnp.abs(theta_fit - theta)[..., 1:] / jnp.abs(theta[..., 1:]), axis=-1)
    phi_err = jnp.max(jnp.abs(phi_fit - phi) / jnp.abs(phi), axis=-1)
    return dict(
        coefficients=(a_t, a_p, b_p),
        m=ms,
        theta=theta,
        phi=phi,
        theta_fit=theta_fit,
        phi_fit=phi_fit,
        theta_err=theta_err,
        phi_err=phi_err,
    )


def paper_coefficients(k_h):
    """Eq A1 of the paper, FOR COMPARISON ONLY (the paper's interpolation of its own fits).

    alpha_theta = 0.0024/k^4 - 0.05/k^3 + 0.013/k^2 + 1/k, alpha_phi = 0.05/k^2 - 0.031/k,
    beta_phi = 0.5/k. The package's own coefficients come from `linear_response`.

    **Arguments:** `k_h` > 0. **Returns:** `(alpha_theta, alpha_phi, beta_phi)`.
    """
    check_k_h(k_h)
    u = 1.0 / jnp.asarray(k_h, dtype=jnp.float64)
    return (
        0.0024 * u**4 - 0.05 * u**3 + 0.013 * u**2 + u,
        0.05 * u**2 - 0.031 * u,
        0.5 * u,
    )
