"""Tests of jaxflick.rod: base motions, stress-free helix, dissipation,
rigid-body limit, implicit vs explicit stepping, step size set by the motion.

Also: the linear theory of the discrete rod and the simulated bending relaxation against it,
gradients through the time stepping, coupling (a) vs (b), and the local-drag (resistive-force)
coupling (closed-form rigid drag, the RFT 6 x 6, bending relaxation)."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxflick  # noqa: F401  (float64)
from jaxflick import geometry, rft
from jaxflick import geometry as Q
from jaxflick import rod as R
from jaxflick.params import Flagellum, Fluid

FL = Flagellum()
MU = 1e-3
EPS = 3 * float(FL.filament_radius)
REV = 1e-2  # one flagellar revolution at 100 Hz (s)
OMEGA = 2 * np.pi / REV


@pytest.fixture(scope="module")
def helix10():
    return R.helix_rod(FL, 10)


@pytest.fixture(scope="module")
def coupling():
    return R.CentrelineCoupling(viscosity=MU, eps=EPS)


def test_base_motions_and_sampled_interpolation():
    pr = R.PrecessingRotation(omega=OMEGA, cone_angle=0.4, precession_rate=OMEGA / 7)
    x, q, v, w = pr.state(0.013)
    axis = Q.qrotate(q, jnp.array([1.0, 0, 0]))
    assert abs(float(axis[0]) - np.cos(0.4)) < 1e-12  # axis stays on the cone
    ts = np.linspace(0, 0.03, 301)
    poses = [pr.pose(t) for t in ts]
    bm = R.BaseMotion(ts, np.array([p[0] for p in poses]), np.array([p[1] for p in poses]))
    for t in (0.00123, 0.0171, 0.0299):
        xa, qa, va, wa = pr.state(t)
        xi, qi, vi, wi = bm.state(t)
        np.testing.assert_allclose(Q.qmat(qi), Q.qmat(qa), atol=2e-5)
        np.testing.assert_allclose(wi, wa, rtol=0, atol=2e-2 * np.linalg.norm(wa))
    with pytest.raises(ValueError, match="times"):
        R.BaseMotion([0.0, 0.0], np.zeros((2, 3)), np.tile([1.0, 0, 0, 0], (2, 1)))
    with pytest.raises(ValueError, match="cone_angle"):
        R.PrecessingRotation(omega=1.0, cone_angle=-0.1, precession_rate=1.0)


@pytest.mark.validation
def test_stress_free_helix(helix10):
    rod = helix10
    f, m = rod.resultants(rod.x_ref, rod.q_ref)
    g, n = rod.loads(rod.x_ref, rod.q_ref)
    fscale = float(FL.EA) * 1e-12  # N: strain 1e-12
    mscale = float(FL.EI) / float(rod.ds) * 1e-12
    assert float(jnp.max(jnp.abs(f))) < fscale and float(jnp.max(jnp.abs(m))) < mscale
    assert float(jnp.max(jnp.abs(g))) < fscale and float(jnp.max(jnp.abs(n))) < mscale
    # intrinsic curvature is that of the helix: |Omega_bend| ~ curvature of the helix
    assert float(jnp.max(jnp.linalg.norm(rod.omega0[:, :2], axis=1))) > 1e5
    # a bent configuration is not stress free
    x2 = rod.x_ref.at[-1].add(jnp.array([0.0, 1e-8, 0.0]))
    assert float(jnp.max(jnp.abs(rod.loads(x2, rod.q_ref)[0]))) > 1e3 * fscale


def test_loads_match_kirchhoff_stretch_forces(helix10):
    """g_k = F_{k+1/2} - F_{k-1/2} (REFERENCES.md) for a stretched/sheared rod."""
    rod = helix10
    x = rod.x_ref * 1.001 + 1e-9 * jnp.sin(jnp.arange(11.0))[:, None]
    f, _ = rod.resultants(x, rod.q_ref)
    g, _ = rod.loads(x, rod.q_ref)
    fp = jnp.concatenate([f, jnp.zeros((1, 3))])
    fm = jnp.concatenate([jnp.zeros((1, 3)), f])
    np.testing.assert_allclose(g, fp - fm, rtol=0, atol=1e-9 * float(jnp.max(jnp.abs(g))))


def _prec(omega, cone, rate):
    # one base-motion class for the fast tests (one compilation)
    return R.PrecessingRotation(omega=omega, cone_angle=cone, precession_rate=rate)


def test_helix_at_rest_stays_at_rest(helix10, coupling):
    base = _prec(0.0, 0.0, 0.0)
    # two saved times, as the stiff-rod test below: one compiled program serves both
    sol = R.simulate(helix10, coupling, base, jnp.array([0.0, 0.01]))
    assert float(jnp.max(jnp.abs(sol.x - sol.x[0]))) < 1e-15
    assert int(sol.num_steps) < 20


def test_mobility_symmetric_positive(helix10, coupling):
    m = coupling.mobility(helix10.x_ref, helix10.q_ref)
    np.testing.assert_allclose(m, m.T, rtol=0, atol=1e-10 * float(jnp.max(jnp.abs(m))))
    assert float(jnp.min(jnp.linalg.eigvalsh(m))) > 0


@pytest.mark.slow
def test_free_rod_energy_never_increases(helix10, coupling):
    rod = helix10
    key = jax.random.PRNGKey(1)
    x0 = rod.x_ref + 2e-8 * jax.random.normal(key, rod.x_ref.shape)
    s0 = R.RodState(x0, rod.q_ref)
    ts = jnp.linspace(0.0, 2e-3, 41)
    sol = R.simulate(rod, coupling, None, ts, state0=s0, rtol=1e-6, atol=1e-8)
    e = np.asarray(jax.vmap(rod.energy)(sol.x, sol.q))
    assert e[-1] < 1e-3 * e[0]
    assert np.all(np.diff(e) <= 1e-9 * e[0]), np.diff(e).max()


def test_stiff_rod_rotates_rigidly_with_rigid_resistance(helix10, coupling):
    import equinox as eqx

    rod = eqx.tree_at(
        lambda r: (r.EI, r.GJ, r.EA, r.GA),
        helix10,
        (helix10.EI * 1e3, helix10.GJ * 1e3, helix10.EA * 1e3, helix10.GA * 1e3),
    )
    base = _prec(OMEGA, 0.0, 0.0)
    t1 = 0.25 * REV
    sol = R.simulate(rod, coupling, base, jnp.array([0.0, t1]), rtol=1e-6, atol=1e-6)
    rig = R.rigid_state(rod, base, t1)
    dev = float(jnp.max(jnp.linalg.norm(sol.x[-1] - rig.x, axis=1)))
    print(f"\nstiff rod (x1000): max deviation from rigid {dev:.2e} m")
    assert dev < 1e-3 * float(FL.helix_radius), dev
    u, w, g, m = R.velocities(rod, coupling, base, t1, sol.x[-1], sol.q[-1])
    F, T = R.total_load(sol.x[-1], g, m, jnp.zeros(3))
    res = R.rigid_resistance(coupling, rig.x, rig.q, jnp.zeros(3))
    FT = res @ jnp.array([0, 0, 0, OMEGA, 0, 0])
    print(f"total force {np.asarray(F)} vs rigid {np.asarray(FT[:3])} N")
    print(f"total torque {np.asarray(T)} vs rigid {np.asarray(FT[3:])} N m")
    np.testing.assert_allclose(F, FT[:3], rtol=0, atol=5e-3 * float(jnp.linalg.norm(FT[:3])))
    np.testing.assert_allclose(T, FT[3:], rtol=0, atol=5e-3 * float(jnp.linalg.norm(FT[3:])))
    np.testing.assert_allclose(
        w, jnp.broadcast_to(jnp.array([OMEGA, 0, 0]), w.shape), atol=2e-3 * OMEGA
    )
    # left-handed helix turning about +x: force on the fluid along +x (thrust on the
    # flagellum along -x: it pushes the cell toward -x)
    print(f"\nrigid helix, omega={OMEGA:.1f}/s: force on fluid {np.asarray(FT[:3])} N")
    assert float(FT[0]) > 0


@pytest.mark.validation
def test_implicit_matches_explicit_euler(helix10, coupling):
    """ROS2 vs forward Euler, dt = 4e-9 s (stability limit 2/|lambda_max| ~ 6.4e-9 s for N =
    10), over 1e-4 s (1/100 revolution)."""
    base = _prec(OMEGA, 0.3, OMEGA / 5)
    t1 = 1e-4
    eul = R.simulate_euler(helix10, coupling, base, 0.0, 4e-9, 25_000)
    imp = R.simulate(helix10, coupling, base, jnp.array([0.0, t1]), rtol=1e-6, atol=1e-7)
    rig = R.rigid_state(helix10, base, t1).x
    defl = float(jnp.max(jnp.linalg.norm(eul.x[-1] - rig, axis=1)))
    diff = float(jnp.max(jnp.linalg.norm(imp.x[-1] - eul.x[-1], axis=1)))
    print(
        f"\nmax deformation {defl:.3e} m, |implicit - Euler| {diff:.3e} m, "
        f"implicit steps {int(imp.num_steps)} vs 25000 Euler steps"
    )
    assert defl > 1e-10
    assert diff < 1e-2 * defl


def test_step_is_set_by_the_motion(helix10, coupling):
    base = _prec(OMEGA, 0.3, OMEGA / 5)
    sol = R.simulate(helix10, coupling, base, jnp.array([0.0, REV]))
    print(f"\none revolution: {int(sol.num_steps)} accepted, {int(sol.num_rejected)} rejected")
    assert int(sol.num_steps) <= 100  # mean step >= 1/100 revolution
    stretch, seg = R.arclength_change(sol)
    assert float(jnp.max(jnp.abs(seg))) < 2e-3


def test_bad_input():
    with pytest.raises(ValueError, match="eps"):
        R.CentrelineCoupling(viscosity=MU, eps=-1.0)
    with pytest.raises(ValueError, match="n_segments"):
        R.helix_rod(FL, 1)
    with pytest.raises(ValueError, match="solver"):
        R.simulate(
            R.helix_rod(FL, 4),
            R.CentrelineCoupling(viscosity=MU, eps=EPS),
            None,
            [0.0, 1.0],
            solver="rk4",
        )


def _np_kernels(h, e):
    """Regularized Stokeslet, rotlet, dipole (Cortez et al. 2005; Olson, Lim & Cortez 2013)
    written out in NumPy for one pair offset h (3,) and blob size e."""
    r2, d = h @ h, h @ h + e**2
    s = ((r2 + 2 * e**2) * np.eye(3) + np.outer(h, h)) / (8 * np.pi * d**1.5)
    cx = np.array([[0, -h[2], h[1]], [h[2], 0, -h[0]], [-h[1], h[0], 0]])
    r = -0.5 * (2 * r2 + 5 * e**2) / (8 * np.pi * d**2.5) * cx
    d1 = (10 * e**4 - 7 * e**2 * r2 - 2 * r2**2) / (8 * np.pi * d**3.5)
    d2 = (21 * e**2 + 6 * r2) / (8 * np.pi * d**3.5)
    return s, r, 0.25 * (d1 * np.eye(3) + d2 * np.outer(h, h))


def _direct_quadrature_mobility(x, ds, eps, counts, points=None, points_eps=None):
    """Reference by explicit loops: node k's load spread over its arclength share
    [s_k - ds_{k-1}/2, s_k + ds_k/2] at counts[k] bin midpoints along the chords (at the
    node itself if ds is None), each block the mean of the kernels over both nodes' points
    with pair eps sqrt((e_i^2 + e_j^2) / 2); with `points`, the (6n, 3 n_p) coupling."""
    x, eps = np.asarray(x), np.asarray(eps)
    n = x.shape[0]
    quad = []
    for k in range(n):
        if ds is None:
            quad.append([x[k]])
            continue
        back = 0.5 * ds[k - 1] if k > 0 else 0.0
        ahead = 0.5 * ds[k] if k < n - 1 else 0.0
        pts = []
        for b in range(counts[k]):
            s = -back + (back + ahead) * (b + 0.5) / counts[k]
            if s >= 0:
                pts.append(x[k] + s * (x[k + 1] - x[k]) / ds[k] if k < n - 1 else x[k])
            else:
                pts.append(x[k] + s * (x[k] - x[k - 1]) / ds[k - 1])
        quad.append(pts)

    def e(a, b):
        return np.sqrt(0.5 * (a**2 + b**2))

    if points is None:
        m = np.zeros((6 * n, 6 * n))
        for i in range(n):
            for j in range(n):
                blk = np.zeros((6, 6))
                for pa in quad[i]:
                    for pb in quad[j]:
                        st, r, dp = _np_kernels(pa - pb, e(eps[i], eps[j]))
                        blk += np.block([[st, r], [r, dp]])
                m[6 * i : 6 * i + 6, 6 * j : 6 * j + 6] = blk / (len(quad[i]) * len(quad[j]))
        return m / MU
    m = np.zeros((6 * n, 3 * len(points)))
    for i in range(n):
        for j, (pb, eb) in enumerate(zip(points, points_eps)):
            blk = np.zeros((6, 3))
            for pa in quad[i]:
                st, r, _ = _np_kernels(pa - pb, e(eps[i], eb))
                blk += np.concatenate([st, r])
            m[6 * i : 6 * i + 6, 3 * j : 3 * j + 3] = blk / len(quad[i])
    return m / MU


def test_centreline_quadrature_matches_direct_pair_sum():
    """Per-node eps and per-node quadrature counts (mixed, so several count groups) vs an
    explicit loop over node pairs and their quadrature points (`_direct_quadrature_mobility`),
    for the rod-rod mobility and the coupling to outside point forces: equal to 1e-12."""
    rod = R.helix_rod(FL, 5)
    rng = np.random.default_rng(3)
    x = rod.x_ref + 2e-8 * rng.standard_normal(rod.x_ref.shape)
    ds = np.full(5, float(rod.ds)) * (1 + 0.2 * rng.random(5))
    eps = EPS * (1 + 0.5 * rng.random(6))
    counts = (1, 3, 1, 2, 3, 2)
    cp = R.CentrelineCoupling(viscosity=MU, eps=eps, ds=ds, n_sub=counts)
    ref = _direct_quadrature_mobility(x, ds, eps, counts)
    got = np.asarray(eqx.filter_jit(lambda c, y: c.mobility(y, None))(cp, x))
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
    pts = 1e-6 * rng.standard_normal((4, 3))
    pe = EPS * (1 + rng.random(4))
    ref_p = _direct_quadrature_mobility(x, ds, eps, counts, pts, pe)
    got_p = np.asarray(eqx.filter_jit(type(cp).point_mobility)(cp, x, pts, pe))
    np.testing.assert_allclose(got_p, ref_p, rtol=1e-12, atol=1e-12 * np.abs(ref_p).max())
    # one count for all nodes, and the defaults (scalar eps, one point per node)
    cp1 = R.CentrelineCoupling(viscosity=MU, eps=eps, ds=ds, n_sub=2)
    ref1 = _direct_quadrature_mobility(x, ds, eps, (2,) * 6)
    np.testing.assert_allclose(cp1.mobility(x, None), ref1, rtol=1e-12, atol=1e-12 * ref1.max())
    ref0 = _direct_quadrature_mobility(x, None, np.full(6, EPS), (1,) * 6)
    got0 = R.CentrelineCoupling(viscosity=MU, eps=EPS).mobility(x, None)
    np.testing.assert_allclose(got0, ref0, rtol=1e-12, atol=1e-12 * ref0.max())
    assert R.quadrature_counts(ds, eps) == tuple(
        int(max(1, np.ceil(max(a, b) / e))) for a, b, e in zip(np.r_[0, ds], np.r_[ds, 0], eps)
    )


def test_centreline_quadrature_bad_input():
    with pytest.raises(ValueError, match="ds"):
        R.CentrelineCoupling(viscosity=MU, eps=EPS, n_sub=3)
    with pytest.raises(ValueError, match="n_sub"):
        R.CentrelineCoupling(viscosity=MU, eps=EPS, ds=1e-7, n_sub=0)


def test_ros2_with_lagged_aux_is_second_order():
    """`ros2_solve` with `aux` (state-dependent data of f evaluated at the stage point and
    reused at the next step) on y' = -a(y) y, a(y) = 1 + y^2 (closed form: y^2 = c e^{-2t} /
    (1 - c e^{-2t}), c = y0^2 / (1 + y0^2)) with fixed steps: errors fall 4x per halving
    (fitted order within 0.3 of 2), as without the lag."""

    def exact(t, y0=1.0):
        c = y0**2 / (1 + y0**2) * np.exp(-2 * t)
        return np.sqrt(c / (1 - c))

    @jax.jit
    def solve(h):
        return run(h, True), run(h, False)

    def run(h, lagged):
        ts = jnp.asarray([1.0])
        kw = dict(rtol=1e3, atol=1e3, dt0=h, dt_max=h, max_steps=10_000)
        if lagged:
            ys, _ = R.ros2_solve(
                lambda t, y, a: -a * y,
                0.0,
                jnp.array([1.0]),
                ts,
                aux=lambda y: 1.0 + y**2,
                derivs=lambda t, y, a: (-a * y, 0.0 * y, jnp.diag(-a)),
                **kw,
            )
        else:
            ys, _ = R.ros2_solve(lambda t, y: -(1 + y**2) * y, 0.0, jnp.array([1.0]), ts, **kw)
        return ys[-1, 0]

    hs = np.array([0.1, 0.05, 0.025])
    out = np.array([solve(jnp.asarray(h)) for h in hs])  # (3, 2): lagged, not lagged
    for j, name in enumerate(("lagged", "exact")):
        errs = np.abs(out[:, j] - exact(1.0))
        order = np.polyfit(np.log(hs), np.log(errs), 1)[0]
        print(name, errs, "order", order)
        assert abs(order - 2.0) < 0.3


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
# which for ds -> 0 and k eps -> 0 is Euler-Bernoulli's EI k^4 / zeta_perp(k) (the issue's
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


def _stiffness_symbol(k, ds, ei, ga):
    """K(k) (2, 2) per unit length of the discrete rod (ds = 0: the continuum, a = ik, b = 1)."""
    if ds == 0:
        a, b = 1j * k, 1.0 + 0j
    else:
        a, b = (np.exp(1j * k * ds) - 1) / ds, (1 + np.exp(1j * k * ds)) / 2
    return np.array(
        [
            [ga * abs(a) ** 2, -ga * np.conj(a) * b],
            [-ga * np.conj(b) * a, ga * abs(b) ** 2 + ei * abs(a) ** 2],
        ]
    )


def _rates(m, kmat):
    """(slow, fast) relaxation rates (1/s): eigenvalues of M K (real, positive)."""
    ev = np.sort(np.linalg.eigvals(m @ kmat).real)
    return ev[0], ev[1]


def _euler_bernoulli(k, ei, eps, mu):
    """The issue's EI k^4 / zeta_perp(k) (continuous line, no shear, no frame rotation)."""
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
    slow_c = _rates(mc, _stiffness_symbol(k, 0, ei, ga))[0]
    dss = 6e-6 / np.array([96, 192, 384, 768, 1536])
    err = [
        abs(
            _rates(_kernel_sums_lattice(k, h, EPS, MU), _stiffness_symbol(k, h, ei, ga))[0] / slow_c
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
    stiff = _rates(mc, _stiffness_symbol(k, 0, ei, 1e4 * ga))[0]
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
                _rates(m_e, _stiffness_symbol(k, 0, ei, 1e6 * ga))[0]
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
    slow0, fast0 = _rates(_kernel_sums_lattice(k0, ds, EPS, MU), _stiffness_symbol(k0, ds, ei, ga))
    t1 = 1.0 / slow0
    yh = np.stack([np.fft.rfft(w0), np.fft.rfft(th0)], 1)
    yh1 = np.stack(
        [expm(-m @ _stiffness_symbol(kx, ds, ei, ga) * t1) @ y for m, kx, y in zip(msyms, kk, yh)]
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


@pytest.mark.validation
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


@pytest.mark.slow
def test_couplings_a_and_b_over_the_same_motion():
    """Same rod (helix, N = 10), same base motion (precession: spin 100 Hz, cone 0.3 rad,
    precession at spin/10), same window (half a revolution, from the rigid configuration),
    coupling (a) (6 x 3 surface Stokeslets per segment) vs (b) (centreline, eps = 3a).

    Measured (2 cores): |r - r0|_a / |r - r0|_b rises from 0.97 to 1.18 over the window and the
    deformations differ by 10-21% (relative L2 over the nodes). Why: the deflection is set by
    drag against bending stiffness, and (a)'s rigid resistance is 43-64% larger on the diagonal
    (a different effective filament thickness: surface blobs of eps_s ~ 31 nm on the 16 nm
    cylinder vs centreline blobs of 48 nm). Early on the deflection is set by how the base
    reaction drags the rest of the rod (the non-local part of the mobility, similar in both);
    the lowest bending mode relaxes in several revolutions, after which the ratio approaches
    the resistance ratio: a 3-revolution run (benchmarks/results_rod.md) gives 1.45-1.59 from
    the second revolution on, shapes 45-61% apart. Asserted:
    the same deformation pattern (cosine of the two node-deviation fields > 0.99 at the end;
    measured 0.9997: the two differ mainly in magnitude) and 0.9 <= ratio <= the largest
    diagonal resistance ratio at every save time.
    """
    rod = R.helix_rod(FL, 10)
    ds = float(rod.ds)
    cpb = R.CentrelineCoupling(viscosity=MU, eps=EPS)
    cpa = R.SegmentCoupling(
        viscosity=MU, radius=A, length=ds, eps=R.SegmentCoupling.default_eps(A, ds, 6, 3)
    )
    rev = 1e-2
    om = 2 * np.pi / rev
    base = R.PrecessingRotation(omega=om, cone_angle=0.3, precession_rate=om / 10)
    ts = jnp.linspace(0.0, 0.5 * rev, 11)
    st = R.initial_state(rod, base, 0.0)
    diag = np.diag(R.rigid_resistance(cpa, st.x, st.q, st.x[0])) / np.diag(
        R.rigid_resistance(cpb, st.x, st.q, st.x[0])
    )
    sols = {name: R.simulate(rod, cp, base, ts) for name, cp in (("a", cpa), ("b", cpb))}
    rig = np.asarray(jax.vmap(lambda t: R.rigid_state(rod, base, t).x)(ts))
    dev = {k: (np.asarray(s.x) - rig).reshape(len(ts), -1) for k, s in sols.items()}
    da = np.asarray(R.endpoint_displacement(rod, base, sols["a"]))[1:]
    db = np.asarray(R.endpoint_displacement(rod, base, sols["b"]))[1:]
    ratio = da / db
    shape = np.linalg.norm(dev["a"] - dev["b"], axis=1)[1:] / np.linalg.norm(dev["b"], axis=1)[1:]
    cos = np.dot(dev["a"][-1], dev["b"][-1]) / (
        np.linalg.norm(dev["a"][-1]) * np.linalg.norm(dev["b"][-1])
    )
    print(
        f"\nrigid resistance diag (a)/(b): {np.round(diag, 3)}\n"
        f"t / rev: {np.round(np.asarray(ts[1:]) / rev, 2)}\n"
        f"|r - r0| (b) nm: {np.round(db * 1e9, 1)}\n|r - r0| (a) nm: {np.round(da * 1e9, 1)}\n"
        f"ratio (a)/(b): {np.round(ratio, 3)}\nshape difference |dev_a - dev_b| / |dev_b|: "
        f"{np.round(shape, 3)}; cosine at the end {cos:.4f}; steps a {int(sols['a'].num_steps)},"
        f" b {int(sols['b'].num_steps)}"
    )
    assert cos > 0.99
    assert np.all(ratio >= 0.9) and np.all(ratio <= diag.max())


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
    slow0 = np.sort(np.linalg.eigvals(msym @ _stiffness_symbol(k0, ds, ei, ga)).real)[0]
    kc = np.array([[ga * k0**2, -1j * ga * k0], [1j * ga * k0, ga + ei * k0**2]])
    cont = np.sort(np.linalg.eigvals(msym @ kc).real)[0]
    eb = ei * k0**4 / ((ZPERP + ztilt * k0**2) * (1 + ei * k0**2 / ga))
    slow2 = np.sort(np.linalg.eigvals(msym @ _stiffness_symbol(k0, ds / 2, ei, ga)).real)[0]
    t1 = 1.0 / slow0
    kk = 2 * np.pi * np.fft.rfftfreq(n + 1, ds)
    yh = np.stack([np.fft.rfft(w0), np.fft.rfft(th0)], 1)
    yh1 = np.stack(
        [expm(-msym @ _stiffness_symbol(kx, ds, ei, ga) * t1) @ y for kx, y in zip(kk, yh)]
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
