"""The rod's local-drag (resistive-force) coupling: closed-form drag of a straight rigid rod,
the helix's 6 x 6 against jaxflick.rft, bending relaxation against linear theory."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import rod_stiffness_symbol

import jaxflick  # noqa: F401  (float64)
from jaxflick import geometry as Q
from jaxflick import rft
from jaxflick import rod as R
from jaxflick.params import Flagellum, Fluid

FL = Flagellum()
MU = 1e-3
A = float(FL.filament_radius)
ZPAR, ZPERP = (float(z) for z in rft.drag_coefficients(FL, Fluid(MU)))


def _straight(length, n, direction=(1.0, 0.0, 0.0), ga=None):
    return R.straight_rod(
        length,
        n,
        EI=FL.EI,
        GJ=FL.GJ,
        EA=FL.EA,
        GA=FL.GA if ga is None else ga,
        radius=A,
        direction=direction,
    )


@pytest.mark.validation
def test_rigid_straight_rod_drag_closed_form():
    """Straight rod (random direction), rigid translation and rotation about its centre:
    F = -(zeta_par L U_par + zeta_perp L U_perp), T_axial = -4 pi mu a^2 L W_par, and the
    perpendicular rotation zeta_perp (L^3 / 12 + h^2 L / 6) + zeta_tilt L: the trapezoid
    rule on s^2 is exact up to its h^2 term (h = L / N), plus the cross-sections' own turning
    (zeta_tilt = 4 pi mu a^2)."""
    length, n = 4.59e-6, 20
    d = np.array([0.3, -0.5, 0.8])
    d = d / np.linalg.norm(d)
    rod = _straight(length, n, direction=d)
    cp = R.LocalDragCoupling.for_rod(rod, MU, ZPAR, ZPERP)
    x, q = rod.x_ref, rod.q_ref
    centre = 0.5 * (x[0] + x[-1])
    res = np.asarray(R.rigid_resistance(cp, x, q, centre))
    tt = np.outer(d, d)
    p = np.eye(3) - tt
    np.testing.assert_allclose(res[:3, :3], length * (ZPAR * tt + ZPERP * p), rtol=1e-10)
    np.testing.assert_allclose(res[:3, 3:], 0.0, atol=1e-12 * ZPERP * length**2)
    zrot = 4 * np.pi * MU * A**2
    h = length / n
    perp = ZPERP * (length**3 / 12 + h**2 * length / 6) + zrot * length
    rr = res[3:, 3:]
    assert abs(d @ rr @ d / (zrot * length) - 1) < 1e-9
    e1 = p[:, 0] / np.linalg.norm(p[:, 0])
    assert abs(e1 @ rr @ e1 / perp - 1) < 1e-9
    # the pure function gives the same drag as the mobility: u = M g  <=>  f = -g
    key = jax.random.PRNGKey(1)
    g = jax.random.normal(key, (n + 1, 6)) * jnp.array([1e-12] * 3 + [1e-19] * 3)
    vel = (cp.mobility(x, q) @ g.reshape(-1)).reshape(-1, 6)
    f, tau = R.local_drag(
        Q.qmat(q)[:, :, 2],
        vel[:, :3],
        vel[:, 3:],
        cp.lengths,
        ZPAR,
        ZPERP,
        cp.zeta_rot,
        cp.zeta_tilt,
    )
    np.testing.assert_allclose(f, -g[:, :3], rtol=1e-10, atol=1e-24)
    np.testing.assert_allclose(tau, -g[:, 3:], rtol=1e-10, atol=1e-31)
    with pytest.raises(ValueError, match="zeta_perp"):
        R.LocalDragCoupling.for_rod(rod, MU, ZPAR, -1.0)
    with pytest.raises(ValueError, match="lengths"):
        R.LocalDragCoupling.for_rod(_straight(length, 10), MU, ZPAR, ZPERP).mobility(x, q)


def test_helix_resistance_equals_rft_centreline_resistance():
    """On the Table I helix the coupling's rigid 6 x 6 equals `rft.centreline_resistance` (the
    same trapezoid sum of the same local drag) in the force rows; the torque-rotation block adds
    exactly the nodes' own rotational drag, sum_k l_k (zeta_rot t t^T + zeta_tilt P), which is
    4 pi mu a^2 L I (zeta_tilt = zeta_rot by default)."""
    n = 40
    rod = R.helix_rod(FL, n)
    cp = R.LocalDragCoupling.for_rod(rod, MU, flagellum=FL)
    assert abs(float(cp.zeta_par) / ZPAR - 1) < 1e-14
    res = np.asarray(R.rigid_resistance(cp, rod.x_ref, rod.q_ref, jnp.zeros(3)))
    ref = np.asarray(rft.centreline_resistance(FL, Fluid(MU), n=n + 1))
    scale = np.sqrt(np.outer(np.diag(ref), np.diag(ref)))
    np.testing.assert_allclose(res[:3] / scale[:3], ref[:3] / scale[:3], atol=1e-6)
    own = float(cp.zeta_rot) * float(np.sum(cp.lengths)) * np.eye(3)
    np.testing.assert_allclose(
        (res[3:, 3:] - own) / scale[3:, 3:], ref[3:, 3:] / scale[3:, 3:], atol=1e-6
    )


@pytest.mark.parametrize("shear_factor", [1.0, 100.0])
@pytest.mark.validation
def test_bending_relaxation_matches_linear_theory(shear_factor):
    """Free straight rod, w = A0 sin(k s) exp(-(s - L/2)^2 / (2 sigma^2)) (A0 k = 0.03), local
    drag. Linear theory of this discretization: each FFT mode of (w, theta) evolves by
    exp(-M K t), M = diag(1 / zeta_perp, 1 / zeta_tilt) (interior nodes), K the discrete
    stiffness symbol. Its continuum limit (K with a = ik, b = 1) is, for GA -> inf,
    Euler-Bernoulli's EI k^4 / (zeta_perp + zeta_tilt k^2) (the cross-sections' turning adds
    zeta_tilt k^2 = 4.7% here), and with Table I's GA the Timoshenko beam's, lowered by
    ~1 / (1 + EI k^2 / GA). Simulated over one e-fold: rate within 1% of the discrete
    prediction and shape within 1% where the envelope exceeds 5% (the free ends, whose
    half-length nodes the periodic FFT does not see, move by up to 0.2 A0 differently;
    nonlinearity; rtol 1e-4); the discrete rate converges to the continuum one at second
    order (1.8% and 5.1% off at k ds = 0.79)."""
    from scipy.linalg import expm

    length, n = 4e-6, 32
    ga = shear_factor * float(FL.GA)
    ei = float(FL.EI)
    rod = _straight(length, n, ga=ga)
    cp = R.LocalDragCoupling.for_rod(rod, MU, ZPAR, ZPERP)
    ds = length / n
    s = np.linspace(0, length, n + 1)
    k0 = 2 * np.pi / 1e-6
    w0 = 5e-9 * np.sin(k0 * s) * np.exp(-((s - length / 2) ** 2) / (2 * 0.65e-6**2))
    x0 = np.stack([s, w0, 0 * s], 1)
    tang = np.gradient(x0, s, axis=0)
    tang = tang / np.linalg.norm(tang, axis=1, keepdims=True)
    frames = jax.vmap(lambda t: Q.qbetween(jnp.array([0, 0, 1.0]), t))(jnp.asarray(tang))
    d3 = np.asarray(Q.qmat(frames))[:, :, 2]
    th0 = np.arctan2(d3[:, 1], d3[:, 0])
    ztilt = float(cp.zeta_tilt)
    msym = np.diag([1 / ZPERP, 1 / ztilt])
    slow0 = np.sort(np.linalg.eigvals(msym @ rod_stiffness_symbol(k0, ds, ei, ga)).real)[0]
    kc = np.array([[ga * k0**2, -1j * ga * k0], [1j * ga * k0, ga + ei * k0**2]])
    cont = np.sort(np.linalg.eigvals(msym @ kc).real)[0]
    eb = ei * k0**4 / ((ZPERP + ztilt * k0**2) * (1 + ei * k0**2 / ga))
    slow2 = np.sort(np.linalg.eigvals(msym @ rod_stiffness_symbol(k0, ds / 2, ei, ga)).real)[0]
    t1 = 1.0 / slow0
    kk = 2 * np.pi * np.fft.rfftfreq(n + 1, ds)
    yh = np.stack([np.fft.rfft(w0), np.fft.rfft(th0)], 1)
    yh1 = np.stack(
        [expm(-msym @ rod_stiffness_symbol(kx, ds, ei, ga) * t1) @ y for kx, y in zip(kk, yh)]
    )
    w_pred = np.fft.irfft(yh1[:, 0], n + 1)
    sol = R.simulate(
        rod,
        cp,
        None,
        jnp.array([0.0, t1]),
        state0=R.RodState(jnp.asarray(x0), frames),
        rtol=1e-6,
        atol=1e-7,
        dt0=1e-3 * t1,
    )
    w1 = np.asarray(sol.x[-1, :, 1])
    rate_sim = -np.log(np.dot(w1, w0) / np.dot(w0, w0)) / t1
    rate_pred = -np.log(np.dot(w_pred, w0) / np.dot(w0, w0)) / t1
    inner = np.exp(-((s - length / 2) ** 2) / (2 * 0.65e-6**2)) > 0.05
    shape_err = np.linalg.norm((w1 - w_pred)[inner]) / np.linalg.norm(w_pred[inner])
    print(
        f"\nGA x {shear_factor:g}: discrete slow rate {slow0:.4e} 1/s ({slow0 / cont:.4f} x the "
        f"continuum rate, which is {cont / eb:.4f} x EI k^4 / ((zeta_perp + zeta_tilt k^2)"
        f"(1 + EI k^2 / GA))); "
        f"simulated {rate_sim:.4e} (sim/pred {rate_sim / rate_pred:.4f}); shape error "
        f"{shape_err:.4f}; {int(sol.num_steps)} steps"
    )
    assert abs(rate_sim / rate_pred - 1) < 0.01
    assert shape_err < 0.01
    assert abs(slow0 / cont - 1) < 0.06
    assert abs(slow2 / cont - 1) < 0.3 * abs(slow0 / cont - 1)
    assert abs(cont / eb - 1) < (0.001 if shear_factor > 10 else 0.03)
