"""Slow validation of jaxflick.rod: bending relaxation rate vs linear theory, gradient through
the time stepping vs finite differences, coupling (a) vs coupling (b)."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxflick  # noqa: F401
from jaxflick import rod as R
from jaxflick.params import Flagellum

FL = Flagellum()
MU = 1e-3
A = float(FL.filament_radius)
EPS = 3 * A


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="open gap (issue 5): simulated rate is 0.70x EI k^4/zeta_perp. Suspected cause, not "
    "yet verified: the theory omits the rotational drag of the frames (dipole term, eps = 3a), "
    "which adds ~eps^2 k^2 to the effective drag. strict: a fix makes this test fail until the "
    "marker is removed.",
)
def test_bending_relaxation_rate_matches_linear_theory():
    """Straight free rod, perturbation w = A0 sin(k s) exp(-(s - L/2)^2 / (2 sigma^2)).

    Linear theory, mode by mode: dw_hat/dt = -EI k_d^4 / zeta_perp(k) w_hat with the discrete
    bending symbol k_d = 2 sin(k ds / 2) / ds and zeta_perp(k) = 4 pi mu / (K0(k eps) +
    k eps K1(k eps)), the perpendicular drag per length of a continuous line of these
    regularized Stokeslets (derivation in `centreline_zeta_perp`). The envelope keeps the
    ends unloaded; the prediction is applied to its whole spectrum (FFT). Tolerance 5%:
    neglected are rotational drag of the frames, the discrete sum vs integral, and end effects.
    """
    length, n = 6e-6, 96
    rod = R.straight_rod(length, n, EI=FL.EI, GJ=FL.GJ, EA=FL.EA, GA=FL.GA, radius=A)
    cp = R.CentrelineCoupling(viscosity=MU, eps=EPS)
    s = np.linspace(0, length, n + 1)
    k0 = 2 * np.pi / 1e-6
    w0 = 5e-9 * np.sin(k0 * s) * np.exp(-((s - length / 2) ** 2) / (2 * (1.0e-6) ** 2))
    x0 = np.stack([s, w0, 0 * s], 1)
    # frames follow the tangent (shear-free start)
    tang = np.gradient(x0, s, axis=0)
    frames = jax.vmap(lambda t: R._quat.qbetween(jnp.array([0, 0, 1.0]), t))(
        jnp.asarray(tang / np.linalg.norm(tang, axis=1, keepdims=True))
    )
    frames = jax.vmap(lambda q: R._quat.qmul(q, R._quat.qaxisangle(jnp.array([0, 0, 1.0]), 0.0)))(
        frames
    )
    # reference frames of the straight rod are qbetween(e_z, e_x); start from the same family
    st0 = R.RodState(jnp.asarray(x0), frames)
    ds = length / n

    # spectral prediction
    kk = 2 * np.pi * np.fft.rfftfreq(n + 1, ds)
    what = np.fft.rfft(w0)
    kd = 2 * np.sin(kk * ds / 2) / ds
    lam = np.zeros_like(kk)
    # perpendicular drag of the DISCRETE line (lattice sum of H1 over the node spacing),
    # printed next to the continuous-line formula
    j = np.arange(-20000, 20001) * ds
    h1 = (j**2 + 2 * EPS**2) / (8 * np.pi * (j**2 + EPS**2) ** 1.5)
    zeta_d = MU / (ds * (h1[None, :] * np.cos(kk[1:, None] * j[None, :])).sum(1))
    lam[1:] = float(FL.EI) * kd[1:] ** 4 / zeta_d
    lam0 = float(FL.EI) * (2 * np.sin(k0 * ds / 2) / ds) ** 4 / R.centreline_zeta_perp(k0, EPS, MU)
    i0 = int(np.argmin(np.abs(kk - k0)))
    print(
        f"\nzeta_perp(k0): continuous line {R.centreline_zeta_perp(k0, EPS, MU):.4e}, "
        f"discrete lattice {zeta_d[i0 - 1]:.4e} N s/m^2"
    )
    t1 = 1.0 / lam0
    w_pred = np.fft.irfft(what * np.exp(-lam * t1), n + 1)
    sol = R.simulate(rod, cp, None, jnp.array([0.0, t1]), state0=st0, rtol=1e-6, atol=1e-7)
    w1 = np.asarray(sol.x[-1, :, 1])
    amp_sim = np.dot(w1, w0) / np.dot(w0, w0)
    amp_pred = np.dot(w_pred, w0) / np.dot(w0, w0)
    rate_sim, rate_pred = -np.log(amp_sim) / t1, -np.log(amp_pred) / t1
    print(
        f"\nrelaxation: EI k^4/zeta_perp = {lam0:.4e} 1/s at k = {k0:.3e} 1/m; spectral "
        f"prediction {rate_pred:.4e}, simulated {rate_sim:.4e} (ratio {rate_sim / rate_pred:.4f})"
    )
    assert abs(rate_sim / rate_pred - 1) < 0.05


@pytest.mark.slow
def test_gradient_of_endpoint_displacement_wrt_EI():
    rod = R.helix_rod(FL, 6)
    cp = R.CentrelineCoupling(viscosity=MU, eps=EPS)
    omega = 2 * np.pi * 100
    base = R.PrecessingRotation(omega=omega, cone_angle=0.3, precession_rate=omega / 5)
    ts = jnp.array([0.0, 1e-3])

    def disp(ei, loop="scan"):
        r = eqx.tree_at(lambda r: (r.EI, r.GJ), rod, (ei, ei))
        sol = R.simulate(r, cp, base, ts, rtol=1e-6, atol=1e-6, loop=loop, max_steps=1500)
        return R.endpoint_displacement(r, base, sol)[-1]

    ei = float(FL.EI)
    g = float(jax.grad(disp)(jnp.asarray(ei)))
    h = 1e-3 * ei
    fd = (float(disp(ei + h, "while")) - float(disp(ei - h, "while"))) / (2 * h)
    print(f"\nd|r-r0|/dEI: autodiff {g:.6e}, central FD {fd:.6e} m/(N m^2)")
    assert g < 0  # stiffer flagellum bends less
    assert abs(g - fd) < 2e-3 * abs(fd)


@pytest.mark.slow
def test_segment_coupling_vs_centreline():
    """Same configuration and loads: velocities from (a) cylinders and (b) centreline."""
    rod = R.helix_rod(FL, 12)
    cpb = R.CentrelineCoupling(viscosity=MU, eps=EPS)
    ds = float(rod.ds)
    cpa = R.SegmentCoupling(
        viscosity=MU,
        radius=A,
        length=ds,
        eps=R.SegmentCoupling.default_eps(A, ds, 6, 4),
        n_around=6,
        n_rings=4,
    )
    base = R.PrecessingRotation(omega=2 * np.pi * 100, cone_angle=0.3, precession_rate=125.0)
    st = R.initial_state(rod, base, 0.0)
    ua, wa, _, _ = R.velocities(rod, cpa, base, 0.0, st.x, st.q)
    ub, wb, _, _ = R.velocities(rod, cpb, base, 0.0, st.x, st.q)
    ra = R.rigid_resistance(cpa, st.x, st.q, st.x[0])
    rb = R.rigid_resistance(cpb, st.x, st.q, st.x[0])
    rel = np.abs(np.diag(ra) / np.diag(rb) - 1)
    print(f"\nrigid resistance diag (a)/(b) - 1: {np.round(np.diag(ra) / np.diag(rb) - 1, 3)}")
    print(
        f"velocity difference |u_a - u_b| / |u_b|: "
        f"{float(jnp.linalg.norm(ua - ub) / jnp.linalg.norm(ub)):.3f}"
    )
    # measured: (a) is 37-60% more resistive than (b) at these discretizations (6 x 4 surface
    # points per segment, eps = half their spacing; centreline eps = 3a); asserted: within 2x
    assert np.all(rel < 1.0)
