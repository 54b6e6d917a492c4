"""The discrete rod's linear theory: its Fourier symbol converges to the continuum
(Euler-Bernoulli with regularized-Stokeslet mobility), and the simulated bending relaxation
matches its rates."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import rod_stiffness_symbol

import jaxflick  # noqa: F401  (float64)
from jaxflick import geometry
from jaxflick import rod as R
from jaxflick.params import Flagellum

FL = Flagellum()
MU = 1e-3
EPS = 3 * float(FL.filament_radius)
A = float(FL.filament_radius)


# ---------------------------------------------------------------------------------------------
# Linear theory of the discrete rod (straight, free, in-plane bending), mode by mode.
#
# Small in-plane motion of a straight rod along x: node displacements w_j (along y) and node
# frame rotations theta_j (about z); a Fourier mode (w_j, theta_j) = (W, Theta) e^{i k s_j}.
# Energy (`Rod.energy`, linearized; half-point frame angle = mean of the node angles):
#     E = ds sum_{j+1/2} [GA/2 ((w_{j+1} - w_j)/ds - (theta_j + theta_{j+1})/2)^2
#                         + EI/2 ((theta_{j+1} - theta_j)/ds)^2]
# so the loads per length are -K(k) (W, Theta), with a = (e^{i k ds} - 1)/ds and
# b = (1 + e^{i k ds})/2 (continuum: a = ik, b = 1),
#     K = [[GA |a|^2, -GA conj(a) b], [-GA conj(b) a, GA |b|^2 + EI |a|^2]].
# Coupling (b) (`CentrelineCoupling`): u_y from g_y is the Stokeslet H1, u_y from m_z the rotlet
# (Q r / 2, odd in r), w_z from m_z the dipole D1 / 4; summed over the lattice r = j ds,
#     M(k) = ds sum_j [[H1, -i (Q r / 2) sin(k r)], [i (Q r / 2) sin(k r), D1 / 4]] (r = j ds) / mu
# (the Stokeslet entry with cos(k r)), a mobility per unit length. The mode evolves as
# d(W, Theta)/dt = -M K (W, Theta): two rates, a slow bending one and a fast shear one.
# Shear-stiff limit (GA -> inf, Theta = i k_t W with k_t = 2 tan(k ds / 2) / ds) the slow rate is
#     EI k_d^2 k_t^2 / zeta_eff,  zeta_eff = e^H M^{-1} e,  e = (1, i k_t),  k_d = 2 sin(k ds/2)/ds,
# which for ds -> 0 and k eps -> 0 is Euler-Bernoulli's EI k^4 / zeta_perp(k) (the textbook
# statement). With Table I's GA, though, the shear length sqrt(EI / GA) = 112 nm is not small
# against 1/k (160 nm at a 1 um wavelength): the rod is a Timoshenko beam, whose slow rate is
# lowered by ~1 / (1 + EI k^2 / GA) = 0.67. That, not a bug, is the 0.70x seen before.
# ---------------------------------------------------------------------------------------------


def _kernel_integrals_continuum(k, eps, mu):
    """M(k) (2, 2) per unit length for a continuous line of blobs (closed forms, Bessel K).

    With I_nu = int cos(k r) (r^2 + eps^2)^{-(nu + 1/2)} dr = c_nu x^nu K_nu(x), x = k eps,
    c_nu = 2 sqrt(pi) / (Gamma(nu + 1/2) 2^nu eps^{2 nu}), and d(x^nu K_nu)/dx = -x^nu K_{nu-1}:
    Stokeslet (I_0 + eps^2 I_1) / (8 pi) = (K_0 + x K_1) / (4 pi); rotlet
    -(1/2) d/dk (2 I_1 + 3 eps^2 I_2) / (8 pi); dipole
    (15 eps^4 I_3 - 3 eps^2 I_2 - 2 I_1) / (32 pi).
    """
    from scipy.special import gamma, kv

    x = k * eps

    def c(nu):
        return 2 * np.sqrt(np.pi) / (gamma(nu + 0.5) * 2**nu * eps ** (2 * nu))

    def i_(nu):
        return c(nu) * x**nu * kv(nu, x)

    def di(nu):  # d I_nu / dk
        return -eps * c(nu) * x**nu * kv(nu - 1, x)

    myy = (i_(0) + eps**2 * i_(1)) / (8 * np.pi)
    myt = -0.5 * (2 * di(1) + 3 * eps**2 * di(2)) / (8 * np.pi)
    mtt = (15 * eps**4 * i_(3) - 3 * eps**2 * i_(2) - 2 * i_(1)) / (32 * np.pi)
    return np.array([[myy, -1j * myt], [1j * myt, mtt]]) / mu


def _kernel_sums_lattice(k, ds, eps, mu, span=2.5e-3):
    """M(k) (2, 2) per unit length for blobs on the lattice r = j ds (|r| <= span, cos^2 taper
    for the conditionally convergent 1/r Stokeslet sum)."""
    jmax = int(span / ds)
    r = np.arange(-jmax, jmax + 1) * ds
    r2 = r**2
    d = r2 + eps**2
    h1 = (r2 + 2 * eps**2) / (8 * np.pi * d**1.5)
    q = (2 * r2 + 5 * eps**2) / (8 * np.pi * d**2.5)
    d1 = (10 * eps**4 - 7 * eps**2 * r2 - 2 * r2**2) / (8 * np.pi * d**3.5)
    taper = np.cos(np.pi * r / (2 * span)) ** 2
    myy = np.sum(h1 * np.cos(k * r) * taper)
    myt = np.sum(0.5 * q * r * np.sin(k * r))
    mtt = np.sum(0.25 * d1 * np.cos(k * r))
    return ds * np.array([[myy, -1j * myt], [1j * myt, mtt]]) / mu


def _rates(m, kmat):
    """(slow, fast) relaxation rates (1/s): eigenvalues of M K (real, positive)."""
    ev = np.sort(np.linalg.eigvals(m @ kmat).real)
    return ev[0], ev[1]


def _euler_bernoulli(k, ei, eps, mu):
    """Euler-Bernoulli's EI k^4 / zeta_perp(k) (continuous line, no shear, no frame rotation)."""
    return ei * k**4 / R.centreline_zeta_perp(k, eps, mu)


def test_linear_theory_of_the_discrete_rod_converges_to_the_continuum():
    """The discrete mode rates (lattice kernel sums, discrete stiffness symbol) converge to the
    continuum ones as ds -> 0, second order (the stiffness symbol; the trapezoidal kernel sums
    converge spectrally once ds < eps); and the continuum slow rate tends to Euler-Bernoulli's
    EI k^4 / zeta_perp as GA -> inf and k eps -> 0."""
    k = 2 * np.pi / 1e-6
    ei, ga = float(FL.EI), float(FL.GA)
    mc = _kernel_integrals_continuum(k, EPS, MU)
    # lattice sums -> closed forms (ds = 5 nm << eps = 48 nm: spectral accuracy)
    np.testing.assert_allclose(_kernel_sums_lattice(k, 5e-9, EPS, MU), mc, rtol=1e-6)
    # Stokeslet entry = the documented zeta_perp formula
    assert abs(mc[0, 0].real * R.centreline_zeta_perp(k, EPS, MU) - 1) < 1e-12
    slow_c = _rates(mc, rod_stiffness_symbol(k, 0, ei, ga))[0]
    dss = 6e-6 / np.array([96, 192, 384, 768, 1536])
    err = [
        abs(
            _rates(_kernel_sums_lattice(k, h, EPS, MU), rod_stiffness_symbol(k, h, ei, ga))[0]
            / slow_c
            - 1
        )
        for h in dss
    ]
    # fit where ds < eps / 2 (the kernel sums are converged; the stiffness symbol is O(ds^2))
    order = np.polyfit(np.log(dss[2:]), np.log(err[2:]), 1)[0]
    print(
        f"\ndiscrete slow rate / continuum - 1 at ds = {dss * 1e9} nm: {np.round(err, 5)}; "
        f"order {order:.2f}"
    )
    assert 1.9 < order < 2.1 and err[0] < 0.05
    # continuum: Timoshenko (Table I's GA) vs shear-stiff vs Euler-Bernoulli
    eb = _euler_bernoulli(k, ei, EPS, MU)
    stiff = _rates(mc, rod_stiffness_symbol(k, 0, ei, 1e4 * ga))[0]
    timo = 1 / (1 + ei * k**2 / ga)
    print(
        f"continuum slow rate / (EI k^4 / zeta_perp): {slow_c / eb:.4f} (Timoshenko factor "
        f"1 / (1 + EI k^2 / GA) = {timo:.4f}); with GA x 1e4: {stiff / eb:.4f} (frame rotation "
        f"and rotlet coupling at k eps = {k * EPS:.2f})"
    )
    assert abs(slow_c / eb / timo - 1) < 0.03
    # shear-stiff and thin: -> Euler-Bernoulli; the deviation is O((k eps)^2)
    devs = []
    for e in (EPS, EPS / 4, EPS / 16):
        m_e = _kernel_integrals_continuum(k, e, MU)
        devs.append(
            abs(
                _rates(m_e, rod_stiffness_symbol(k, 0, ei, 1e6 * ga))[0]
                / _euler_bernoulli(k, ei, e, MU)
                - 1
            )
        )
    print(f"shear-stiff continuum / Euler-Bernoulli - 1 at eps = 3a, 3a/4, 3a/16: {devs}")
    assert devs[2] < devs[1] < devs[0] < 0.05 and devs[2] < 1e-3


def _frame_angle_z(q):
    """Rotation about z (rad) of frames q (n, 4) whose d3 is near e_x."""
    d3 = np.asarray(geometry.qmat(q))[:, :, 2]
    return np.arctan2(d3[:, 1], d3[:, 0])


@pytest.mark.validation
@pytest.mark.parametrize("shear_factor", [1.0, 100.0])
def test_bending_relaxation_rate_matches_linear_theory(shear_factor):
    """Straight free rod, perturbation w = A0 sin(k s) exp(-(s - L/2)^2 / (2 sigma^2)), coupling
    (b): the simulated decay over one e-fold vs the linear theory of THIS discretization (module
    comment above): each FFT mode of (w, theta) evolved by exp(-M K t) with the lattice kernel
    sums and the discrete stiffness symbol. Tolerance 1% on the rate, 2% on the shape:
    neglected are the ends (envelope 1.1% of A0 there, periodic FFT), nonlinearity (A0 k = 0.03)
    and the time-step error (rtol 1e-6). shear_factor = 1: Table I's GA (a Timoshenko beam,
    ~0.69 x EI k^4 / zeta_perp); 100: GA x 100, the shear-stiff limit, ~1.0 x Euler-Bernoulli.
    """
    from scipy.linalg import expm

    length, n = 6e-6, 96
    ga = shear_factor * float(FL.GA)
    rod = R.straight_rod(length, n, EI=FL.EI, GJ=FL.GJ, EA=FL.EA, GA=ga, radius=A)
    cp = R.CentrelineCoupling(viscosity=MU, eps=EPS)
    ds = length / n
    s = np.linspace(0, length, n + 1)
    k0 = 2 * np.pi / 1e-6
    w0 = 5e-9 * np.sin(k0 * s) * np.exp(-((s - length / 2) ** 2) / (2 * (1.0e-6) ** 2))
    x0 = np.stack([s, w0, 0 * s], 1)
    tang = np.gradient(x0, s, axis=0)  # frames follow the (central-difference) tangent
    frames = jax.vmap(lambda t: geometry.qbetween(jnp.array([0, 0, 1.0]), t))(
        jnp.asarray(tang / np.linalg.norm(tang, axis=1, keepdims=True))
    )
    th0 = _frame_angle_z(frames)
    st0 = R.RodState(jnp.asarray(x0), frames)

    ei = float(FL.EI)
    kk = 2 * np.pi * np.fft.rfftfreq(n + 1, ds)
    msyms = [_kernel_sums_lattice(kx, ds, EPS, MU) for kx in kk]
    slow0, fast0 = _rates(
        _kernel_sums_lattice(k0, ds, EPS, MU), rod_stiffness_symbol(k0, ds, ei, ga)
    )
    t1 = 1.0 / slow0
    yh = np.stack([np.fft.rfft(w0), np.fft.rfft(th0)], 1)
    yh1 = np.stack(
        [
            expm(-m @ rod_stiffness_symbol(kx, ds, ei, ga) * t1) @ y
            for m, kx, y in zip(msyms, kk, yh)
        ]
    )
    w_pred = np.fft.irfft(yh1[:, 0], n + 1)
    sol = R.simulate(rod, cp, None, jnp.array([0.0, t1]), state0=st0, rtol=1e-6, atol=1e-7)
    w1 = np.asarray(sol.x[-1, :, 1])
    amp_sim = np.dot(w1, w0) / np.dot(w0, w0)
    amp_pred = np.dot(w_pred, w0) / np.dot(w0, w0)
    rate_sim, rate_pred = -np.log(amp_sim) / t1, -np.log(amp_pred) / t1
    eb = _euler_bernoulli(k0, ei, EPS, MU)
    shape_err = np.linalg.norm(w1 - w_pred) / np.linalg.norm(w_pred)
    print(
        f"\nGA x {shear_factor:g}: k = {k0:.3e} 1/m; mode rates slow {slow0:.4e}, fast (shear) "
        f"{fast0:.4e} 1/s; EI k^4/zeta_perp = {eb:.4e}; discrete linear prediction {rate_pred:.4e}"
        f" ({rate_pred / eb:.4f} x EI k^4/zeta_perp); simulated {rate_sim:.4e} (sim/pred "
        f"{rate_sim / rate_pred:.4f}); shape error {shape_err:.4f}; {int(sol.num_steps)} steps"
    )
    assert abs(rate_sim / rate_pred - 1) < 0.01
    assert shape_err < 0.02
