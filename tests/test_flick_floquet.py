"""Tests of the coupled swimmer's Floquet analysis (`jaxflick.flick` return map, periodic
orbit, multipliers, k_H**), at a small resolution (hook 6, flagellum 6, body 60).

Fast: the Krylov helpers against dense linear algebra, the Newton loop on a known map, the
onset search (`critical_kh`) on a stand-in analysis with a known root, bad input. Slow,
not run by CI (they share one compiled revolution with its tangent, whose compilation takes
minutes): the shape chart, the return map against `simulate`, its JVP against finite
differences, the fixed point (P(x*) = x*), the Arnoldi multipliers against the eigenvalues
of the dense forward-mode dP/du.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxflick  # noqa: F401  (float64)
from jaxflick import flick as F
from jaxflick.flick import _krylov as KR
from jaxflick.flick import _return_map as RM
from jaxflick.params import Motor

SMALL = dict(n_hook=6, n_flagellum=6, n_body=60)
#: hook stiffness of the orbit tests (leading multipliers a complex pair of modulus ~0.7 at
#: the small resolution) and ROS2 steps per revolution
K_H = 0.5
N_STEPS = 24


@pytest.fixture(scope="module")
def model():
    return F.with_k_h(F.flick_swimmer(**SMALL), K_H)


@pytest.fixture(scope="module")
def orbit(model):
    return F.periodic_orbit(model, n_steps=N_STEPS, pieces=1)


@pytest.fixture(scope="module")
def pmap(model, orbit):
    """P in the orbit's chart and its fixed point u*."""
    chart = orbit.chart
    return (lambda u: RM._map_coordinates(model, chart, u, N_STEPS)[0]), chart.coordinates(
        model, orbit.state
    )


@pytest.fixture(scope="module")
def jac(model, orbit, pmap):
    """The dense dP/du at u*, column by column: the JVPs of unit vectors (what jax.jacfwd
    batches), through the same compiled revolution (a batched one would compile again)."""
    _, u = pmap
    chart = orbit.chart
    cols = [RM._map_jvp(model, chart, u, e, N_STEPS)[1] for e in jnp.eye(u.size)]
    return jnp.stack(cols, 1)


def test_arnoldi_and_gmres_on_a_known_matrix():
    """On A = V diag(lam) V^-1 (n = 40, known eigenvalues: a complex pair of modulus 0.95,
    0.8, 0.5 and the rest in [0, 0.1)): 20 Arnoldi steps give the 4 leading eigenvalues to
    1e-10 with orthonormal basis and A Q_k = Q_{k+1} H; GMRES on A - I reaches its relative
    tolerance and the solution is the dense solve's."""
    rng = np.random.default_rng(0)
    n = 40
    lam = np.concatenate(
        [[0.95 * np.exp(0.7j), 0.95 * np.exp(-0.7j), 0.8, 0.5], 0.1 * rng.random(n - 4)]
    )
    # a real matrix with these eigenvalues: the pair as a 2x2 rotation-scaling block
    d = np.diag(lam.real.copy())
    d[0, 0] = d[1, 1] = lam[0].real
    d[0, 1], d[1, 0] = lam[0].imag, -lam[0].imag
    v = rng.standard_normal((n, n))
    a = jnp.asarray(v @ d @ np.linalg.inv(v))
    q, h, k, breakdown = KR.arnoldi(lambda x: a @ x, rng.standard_normal(n), 20)
    assert k == 20 and not breakdown
    np.testing.assert_allclose(q @ q.T, np.eye(21), atol=1e-12)
    np.testing.assert_allclose(a @ q[:20].T, q.T @ h, atol=1e-10)
    ritz = np.linalg.eigvals(np.asarray(h[:20, :20]))
    ritz = ritz[np.argsort(-np.abs(ritz))][:4]
    want = lam[:4][np.argsort(-np.abs(lam[:4]))]
    for w in want:
        assert np.min(np.abs(ritz - w)) < 1e-10
    b = jnp.asarray(rng.standard_normal(n))
    x, steps, rel = KR.gmres(lambda y: a @ y - y, b, 40, 1e-9)
    print("GMRES steps", steps, "relative residual", rel)
    assert rel <= 1e-9 and steps < 40
    np.testing.assert_allclose(x, np.linalg.solve(np.asarray(a) - np.eye(n), b), rtol=1e-7)


@pytest.mark.parametrize("jacobian_error", [0.0, 0.3])
def test_newton_krylov_reaches_a_known_fixed_point(jacobian_error):
    """The periodic orbit's Newton loop (`_krylov.newton_krylov`) on P(u) = A u + b + 0.05
    (u . u) w (n = 60, A non-normal with a spectrum like the return map's: multipliers 0.95,
    -0.8, 0.7, 0.5, the rest < 0.05) from a start 0.3 away: with the exact Jacobian it
    converges quadratically (at most 4 steps to |P(u) - u| <= 1e-11); with one wrong by a
    rank-one term, linearly (more steps), to the same fixed point (1e-10)."""
    rng = np.random.default_rng(3)
    n = 60
    lam = np.concatenate([[0.95, -0.8, 0.7, 0.5], 0.05 * rng.random(n - 4)])
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    v = q + 0.3 * rng.standard_normal((n, n)) / np.sqrt(n)
    a = v @ np.diag(lam) @ np.linalg.inv(v)
    w, b = (rng.standard_normal(n) / np.sqrt(n) for _ in range(2))
    e = jacobian_error * np.outer(rng.standard_normal(n), rng.standard_normal(n)) / n

    def evaluate(u):
        return a @ u + b + 0.05 * (u @ u) * w - u, None

    def linearize(u):
        jac = a + 0.1 * np.outer(w, u) + e - np.eye(n)
        return lambda d: jac @ d

    u_star = np.linalg.solve(np.eye(n) - a, b)
    for _ in range(50):  # the fixed point by exact Newton with a dense Jacobian
        u_star = u_star - np.linalg.solve(
            a + 0.1 * np.outer(w, u_star) - np.eye(n), evaluate(u_star)[0]
        )
    u0 = u_star + 0.3 * rng.standard_normal(n) / np.sqrt(n)
    u, res, it, products, _ = KR.newton_krylov(evaluate, linearize, u0, 1e-11, 30, n, 1e-6)
    print("Newton steps", it, "products", products, "residual", res)
    assert res <= 1e-11
    np.testing.assert_allclose(u, u_star, atol=1e-10)
    assert it <= 4 if jacobian_error == 0.0 else it > 4


@pytest.mark.slow
def test_chart_round_trip_and_size(model, orbit):
    """u -> state -> u is the identity (1e-12); the chart has 6 coordinates per node (no
    quaternion norms, no pose); the orbit's own frames sit at g = 0."""
    chart = orbit.chart
    n = model.n_nodes - 1
    assert chart.size == 6 * n
    u0 = chart.coordinates(model, orbit.state)
    np.testing.assert_allclose(u0[3 * n :], 0.0, atol=1e-14)
    du = 1e-2 * jax.random.normal(jax.random.PRNGKey(1), u0.shape)
    np.testing.assert_allclose(
        chart.coordinates(model, chart.state(model, u0 + du)), u0 + du, atol=1e-12
    )
    dy, rot = chart.split(du)
    assert dy.shape == (n, 3) and rot.shape == (n, 3)


def test_richardson_weights_cancel_the_leading_error_terms():
    """The weights of P_1, P_2, P_4 (steps h, h/2, h/4) sum to 1 and cancel h^2 (level 1) and
    h^3 (level 2): on A(h) = a + h^2 + h^3 + h^4 the level-1 error is -h^3/6 + O(h^4) and the
    level-2 error is the h^4 term only, h^4 / 56 (closed forms)."""
    a, h = 0.7, 0.3

    def combo(level):
        return sum(
            w * (a + (h / k) ** 2 + (h / k) ** 3 + (h / k) ** 4)
            for k, w in RM.RICHARDSON_WEIGHTS[level].items()
        )

    assert combo(0) - a == pytest.approx(h**2 + h**3 + h**4, rel=1e-14)
    assert combo(1) - a == pytest.approx(-(h**3) / 6 - h**4 / 4, rel=1e-12)
    assert combo(2) - a == pytest.approx(h**4 / 56, rel=1e-12)


@pytest.mark.slow
def test_richardson_map_converges_faster_in_the_step(model, orbit):
    """From the orbit's state: the shape after one revolution of the maps with N_STEPS steps
    per piece at levels 0, 1, 2 against the level-2 map with 4 N_STEPS steps per piece (the
    reference): each level's error is below half of the level before (measured: the print)."""
    chart = orbit.chart
    u = chart.coordinates(model, orbit.state)
    fine = RM._map_coordinates(model, chart, u, 4 * N_STEPS, 2)[0]
    errs = [
        float(jnp.max(jnp.abs(RM._map_coordinates(model, chart, u, N_STEPS, r)[0] - fine)))
        for r in (0, 1, 2)
    ]
    print("max |P - P_ref| (nondimensional) by level:", errs)
    assert errs[1] < 0.5 * errs[0] and errs[2] < 0.5 * errs[1]


@pytest.fixture(scope="module")
def multipliers(model, orbit):
    return F.floquet(model, orbit=orbit)


@pytest.mark.slow
def test_return_map_follows_simulate(model, orbit):
    """From the orbit's state, one revolution of the map (N_STEPS equal steps in psi) ends
    where an accurate `simulate` run (rtol = atol = 1e-6) is at the map's period: the motor
    angle within 1e-4 rad of 2 pi, the rod nodes in the motor frame within 5 nm, their
    frames within 1e-3, the body pose within 0.1 nm and 1e-4 (measured 2.6 nm and 3.5e-4 with
    24 steps, 0.9 nm and 1.0e-4 with 48: second order)."""
    v0 = orbit.state
    rev = F.return_map(model, v0, n_steps=N_STEPS, pieces=1)
    assert float(rev.state[7]) == pytest.approx(2 * np.pi, abs=1e-12)
    sol = F.simulate(
        model, np.array([0.0, float(rev.period)]), state0=v0, rtol=1e-6, atol=1e-6, dt_max=2e-5
    )
    a, b = F.unpack(model, rev.state), F.unpack(model, jnp.asarray(sol.ys[-1]))
    gap = {
        k: float(jnp.max(jnp.abs(x - y))) for k, x, y in zip(("xo", "qb", "psi", "Y", "p"), a, b)
    }
    print("map - simulate:", gap, f"period {1e3 * float(rev.period):.4f} ms")
    assert gap["psi"] < 1e-4 and gap["Y"] < 5e-9 and gap["p"] < 1e-3
    assert gap["xo"] < 1e-10 and gap["qb"] < 1e-4


@pytest.mark.slow
def test_map_jvp_matches_finite_differences(pmap, jac):
    """The forward-mode derivative of P (the dense JVP matrix) along a random direction
    equals the Richardson-extrapolated central finite difference (steps 2e-5, 1e-5 in the
    nondimensional chart) to 1e-6 relative, and the two differences approach it at second
    order."""
    p, u = pmap
    d = jax.random.normal(jax.random.PRNGKey(2), u.shape)
    d = d / jnp.linalg.norm(d)
    fd = {}
    for h in (2e-5, 1e-5):
        fd[h] = (p(u + h * d) - p(u - h * d)) / (2 * h)
    rich = (4 * fd[1e-5] - fd[2e-5]) / 3  # Richardson: O(h^4)
    jv = jac @ d
    err = {k: float(jnp.linalg.norm(jv - f) / jnp.linalg.norm(jv)) for k, f in fd.items()}
    err_r = float(jnp.linalg.norm(jv - rich) / jnp.linalg.norm(jv))
    print("relative JVP error: central", err, "Richardson", err_r)
    # the central differences converge to the JVP at second order (P has large third
    # derivatives: ~6e-4 relative at h = 5e-5), and their extrapolation reaches it
    assert 3.0 < err[2e-5] / err[1e-5] < 5.0
    assert err_r < 1e-6


@pytest.mark.slow
def test_periodic_orbit_is_a_fixed_point(model, orbit, pmap):
    """Newton-Krylov reaches |P(u) - u| < 1e-8 (nondimensional); the public map from the
    orbit's state comes back to it (1e-8 in the chart, same period); the counts are
    reported."""
    print(
        f"residual {float(orbit.residual):.2e}, Newton {int(orbit.newton_steps)}, JVPs "
        f"{int(orbit.jvps)}, period {1e3 * float(orbit.period):.4f} ms, displacement "
        f"{1e6 * np.asarray(orbit.displacement)} um"
    )
    assert bool(orbit.converged) and float(orbit.residual) < 1e-8
    assert int(orbit.newton_steps) >= 1 and int(orbit.jvps) >= int(orbit.newton_steps)
    rev = F.return_map(model, orbit.state, n_steps=N_STEPS, pieces=1)
    chart = orbit.chart
    back = chart.coordinates(model, rev.state) - chart.coordinates(model, orbit.state)
    assert float(jnp.linalg.norm(back)) < 1e-8
    assert float(rev.period) == pytest.approx(float(orbit.period), rel=1e-10)
    p, u = pmap
    assert float(jnp.linalg.norm(p(u) - u)) < 1e-8


@pytest.mark.slow
def test_arnoldi_multipliers_match_dense_jacobian(multipliers, jac):
    """The 6 leading Floquet multipliers from Arnoldi on JVPs of P equal the 6 largest
    eigenvalues of the dense forward-mode dP/du at the fixed point to 1e-6."""
    fl = multipliers
    lam = np.linalg.eigvals(np.asarray(jac))
    lam = lam[np.argsort(-np.abs(lam))]
    got = np.asarray(fl.multipliers)
    print("Arnoldi", np.round(got, 7))
    print("dense  ", np.round(lam[:8], 7))
    print("Ritz residuals", np.asarray(fl.ritz_residuals))
    assert got.shape == (6,)
    for g in got:
        assert np.min(np.abs(lam[:8] - g)) < 1e-6
    for w in lam[:6]:
        assert np.min(np.abs(got - w)) < 1e-6
    assert float(fl.spectral_radius) == pytest.approx(np.abs(lam[0]), abs=1e-6)


class _FakeOrbit:
    def __init__(self, k):
        self.period = jnp.asarray(1e-3 * (1 + k))  # s, any smooth function of k
        self.jvps = jnp.asarray(3)


class _FakeFloquet:
    """A Floquet result whose leading multipliers are a complex pair of modulus rho(k)."""

    def __init__(self, model, orbit, k, rho):
        lead = rho(k) * np.exp(0.165j)
        self.multipliers = jnp.asarray([lead, np.conj(lead), 0.3, 0.1])
        self.spectral_radius = jnp.asarray(abs(lead))
        self.angle = jnp.asarray(0.165)
        self.orbit = orbit
        self.krylov_steps = jnp.asarray(5)
        self.k_h = jnp.asarray(k)


@pytest.fixture
def stand_in(monkeypatch):
    """The onset searches' analysis replaced by a stand-in with a known spectral radius
    rho(k) = exp(2 (k0 - k)), root k0 = 0.39. Returns (k0, rho)."""
    from jaxflick.flick import _onset

    k0 = 0.39

    def rho(k):
        return float(np.exp(2.0 * (k0 - k)))

    def per_k(m):
        return float(m.k_h(0.0))

    monkeypatch.setattr(_onset, "periodic_orbit", lambda m, **kw: _FakeOrbit(per_k(m)))
    monkeypatch.setattr(
        _onset,
        "floquet",
        lambda m, orbit, **kw: _FakeFloquet(m, orbit, per_k(m), rho),
    )
    return k0, rho


def test_critical_kh_root_finding_on_a_known_spectral_radius(model, stand_in):
    """The onset search on a stand-in analysis with a known answer (the orbit and the
    multipliers replaced by rho(k) = exp(2 (k0 - k)), root k0 = 0.39): it finds k0 to
    k_tol, brackets it, and reports the pair, its frequency and every analysed k."""
    k0, rho = stand_in
    r = F.critical_kh(model, k_range=(0.35, 0.45), k_tol=1e-7)
    k = float(r.k_h)
    assert k == pytest.approx(k0, rel=1e-6)
    assert abs(float(r.residual)) < 1e-6
    lo, hi = np.asarray(r.bracket)
    assert lo <= k <= hi
    assert abs(complex(r.multipliers_below[0])) > 1 > abs(complex(r.multipliers_above[0]))
    assert bool(r.complex_pair)
    assert float(r.frequency) == pytest.approx(0.165 / (2 * np.pi * 1e-3 * (1 + k)), rel=1e-6)
    ks = np.asarray(r.k_values)
    assert np.all(np.diff(ks) > 0) and ks.size == int(r.analyses)
    np.testing.assert_allclose(np.asarray(r.spectral_radii), [rho(x) for x in ks], rtol=1e-9)
    assert int(r.iterations) <= 8  # Illinois: superlinear
    bare = F.critical_kh(model, k_range=(0.35, 0.45), k_tol=1e-7, probe=None)
    assert float(bare.k_h) == k and int(bare.analyses) == int(r.analyses) - 2
    assert np.all(np.isnan(np.asarray(bare.multipliers_below)))
    assert np.all(np.isnan(np.asarray(bare.multipliers_above)))
    with pytest.raises(ValueError, match="does not bracket"):
        F.critical_kh(model, k_range=(0.40, 0.45))


def test_critical_kh_secant_on_a_known_spectral_radius(model, stand_in):
    """The secant search on the stand-in analysis of the test above (root k0 = 0.39,
    -d rho / dk = 2 there): from 0.37 with a wrong slope (1, half the true one) it finds k0
    to k_tol, the stop decided by the measured slope; the bracket is the closest pair on
    both sides; with a start that never changes sign the bracket is nan."""
    k0, rho = stand_in
    r = F.critical_kh_secant(model, 0.37, 1.0, k_tol=1e-7)
    k = float(r.k_h)
    assert k == pytest.approx(k0, rel=1e-6)
    assert abs(float(r.residual)) < 1e-5
    ks = np.asarray(r.k_values)
    assert ks.size == int(r.analyses) == int(r.iterations) + 1 <= 8
    # the first step (slope 1, half the true 2 x rho) overshoots past the root: bracketed
    lo, hi = np.asarray(r.bracket)
    assert lo < k0 < hi and hi - lo < 0.02 and r.bracketed
    order = np.array([float(h.k_h) for h in r.history])  # in the order run
    assert order[0] == pytest.approx(0.37, rel=1e-12)
    np.testing.assert_allclose(np.sort(order), ks, rtol=1e-12)
    assert order[-1] == pytest.approx(k, rel=1e-12)
    np.testing.assert_allclose(np.asarray(r.spectral_radii), [rho(x) for x in ks], rtol=1e-9)
    assert np.all(np.isnan(np.asarray(r.multipliers_below)))
    probed = F.critical_kh_secant(model, 0.37, 1.0, k_tol=1e-7, probe=0.05)
    below, above = probed.multipliers_below[0], probed.multipliers_above[0]
    assert abs(complex(below)) > 1 > abs(complex(above))
    # the true slope from below: every analysis stays on the soft side, no bracket
    one_sided = F.critical_kh_secant(model, 0.30, 2.0 * rho(0.30), k_tol=1e-3)
    assert float(one_sided.k_h) == pytest.approx(k0, rel=1e-3)
    assert np.all(np.isnan(np.asarray(one_sided.bracket))) and not one_sided.bracketed
    with pytest.raises(ValueError, match="slope"):
        F.critical_kh_secant(model, 0.37, -1.0)
    with pytest.raises(ValueError, match="max_analyses"):
        F.critical_kh_secant(model, 0.37, 1.0, max_analyses=1)
    with pytest.raises(RuntimeError, match="no convergence"):
        F.critical_kh_secant(model, 0.37, 1.0, k_tol=1e-7, max_analyses=2)


@pytest.mark.slow
def test_critical_kh_small_resolution(model):
    """k_H** of the small model with the default map (192 steps per revolution): the
    leading pair on the unit circle at k_H**, outside it below and inside above, a complex
    pair, inside the bracket (0.35, 0.42) that the step-extrapolated maps give
    (benchmarks/results_flick_floquet_convergence_quick_pieces*.md). About an hour on 2
    cores (nine analyses)."""
    r = F.critical_kh(model, k_range=(0.35, 0.42), k_tol=1e-4, progress=True)
    k = float(r.k_h)
    print(f"\nk_H** = {k:.4f}, pair {complex(r.multipliers[0]):.5f}, {float(r.frequency):.1f} Hz")
    assert 0.35 < k < 0.42
    assert abs(float(r.residual)) < 2e-3
    assert abs(complex(r.multipliers_below[0])) > 1 > abs(complex(r.multipliers_above[0]))
    assert bool(r.complex_pair)


def test_bad_input(model):
    m = F.flick_swimmer(
        **SMALL,
        hook_stiffness=F.WindingStiffness(unwound=3.6e-26, wound=2.2e-25, t_wind=0.0, tau=1e-3),
    )
    with pytest.raises(ValueError, match="ConstantStiffness"):
        F.return_map(m, F.initial_state(m))
    with pytest.raises(ValueError, match="n_steps"):
        F.return_map(model, F.initial_state(model), n_steps=2)
    with pytest.raises(ValueError, match="tol"):
        F.periodic_orbit(model, tol=-1.0)
    with pytest.raises(ValueError, match=r"k_range\[1\]"):
        F.critical_kh(model, k_range=(0.5, 0.4))
    with pytest.raises(ValueError, match="krylov_dim"):
        F.floquet(model, krylov_dim=10_000)
    with pytest.raises(ValueError, match="k_h"):
        F.with_k_h(model, -1.0)
    with pytest.raises(ValueError, match="richardson"):
        F.return_map(model, F.initial_state(model), richardson=3)
    with pytest.raises(ValueError, match="richardson"):
        F.periodic_orbit(model, richardson=True)
    with pytest.raises(ValueError, match="pieces"):
        F.periodic_orbit(model, pieces=0)


def test_run_multiplier_recovers_a_known_pair():
    """A section sequence built from a known complex pair (|mu| = 1.012, 0.16 rad per
    revolution), a constant orbit value per component and a faster mode (0.4^n): the fitted
    multiplier is the pair's to 1e-10 without the fast mode, to 1e-6 with it after 30
    sections skipped; the growth rate is log|mu| / period."""
    mu = 1.012 * np.exp(0.16j)
    n = np.arange(60)
    times = 0.9e-3 * (n + 1)
    vec = np.array([0.3 + 0.2j, -0.1 + 0.5j])
    clean = np.real(1e-3 * mu ** n[:, None] * vec[None]) + np.array([0.02, -0.01])
    r = F.run_multiplier(times, clean)
    assert abs(r.multiplier - mu) < 1e-10
    assert abs(r.growth_rate - np.log(1.012) / 0.9e-3) < 1e-6
    assert abs(r.angle - 0.16) < 1e-10 and r.sections == 60 and r.residual < 1e-8
    fast = clean + 1e-3 * 0.4 ** n[:, None] * np.array([1.0, -2.0])
    r2 = F.run_multiplier(times, fast, skip=30)
    assert abs(r2.multiplier - mu) < 1e-6 and r2.sections == 30
    assert abs(F.run_multiplier(times, clean[:, 0]).multiplier - mu) < 1e-10  # one component
    with pytest.raises(ValueError, match="skip"):
        F.run_multiplier(times, clean, skip=-1)
    with pytest.raises(ValueError, match="run longer"):
        F.run_multiplier(times[:6], clean[:6])


def test_section_hook_tangent_at_the_motor_angle_crossings():
    """States with the motor angle growing at a constant rate and a fixed shape: the sections
    fall at t = 2 pi n / rate (exact for a linear psi), the tangent there is the shape's
    hook-end d3; a reversed run is refused."""
    m = F.flick_swimmer(**SMALL)
    v0 = np.asarray(F.initial_state(m, 0.1))
    rate = 2 * np.pi * 1100.0
    ts = np.linspace(0.0, 4.5e-3, 300)
    ys = np.tile(v0, (ts.size, 1))
    ys[:, 7] = rate * ts
    sol = F.FlickSolution(ts, ys, 0, 0, 0.0)
    times, d3 = F.section_hook_tangent(m, sol)
    n = np.arange(1, times.size + 1)
    assert times.size == 4 and np.allclose(times, 2 * np.pi * n / rate, rtol=1e-12, atol=0)
    p = F.unpack(m, jnp.asarray(v0))[4][m.n_hook - 1]
    from jaxflick.geometry import qmat

    assert np.allclose(d3, np.asarray(qmat(p))[:, 2][None], atol=1e-14)
    assert np.degrees(np.arccos(d3[0, 0])) == pytest.approx(np.degrees(0.1), abs=1e-8)
    ys[:, 7] = -rate * ts
    with pytest.raises(ValueError, match="forward run"):
        F.section_hook_tangent(m, F.FlickSolution(ts, ys, 0, 0, 0.0))


#: `flick.critical_kh`'s onset at the small resolution with the default map
#: (benchmarks/results_flick_floquet_onset_small.md; about an hour to compute, not rerun here)
KH_STAR_SMALL = 0.3841


@pytest.mark.validation
def test_direct_integration_brackets_the_onset():
    """The onset k_H** at the small resolution checked without the return map: `simulate`
    (adaptive ROS2 in time, rtol 1e-4) for 40 ms from a 2.9 deg tilt at k_H** -/+ 0.03, the
    hook's end tangent at each section, the leading multiplier of that sequence
    (`run_multiplier`, after 10 revolutions): it grows below k_H** and decays above it, and
    the mode turns by the critical pair's angle (0.161 rad per revolution) within 0.02.
    (At rtol 1e-5 over 60 ms the multipliers are within 7e-4 of `floquet`'s on both sides:
    benchmarks/results_flick_onset_direct.md.)"""
    model = F.flick_swimmer(**SMALL, motor=Motor(2000e-21))
    ts = np.arange(0.0, 40e-3 + 5e-6, 1e-5)
    fits = {}
    for k in (KH_STAR_SMALL - 0.03, KH_STAR_SMALL + 0.03):
        m = F.with_k_h(model, k)
        sol = F.simulate(m, ts, tilt=0.05, rtol=1e-4, atol=1e-4, chunk=200)
        times, d3 = F.section_hook_tangent(m, sol)
        fits[k] = F.run_multiplier(times, d3[:, 1:], skip=10)
        print(f"k_H {k:.4f}: |mu| {abs(fits[k].multiplier):.5f}, angle {fits[k].angle:.4f}")
    below, above = fits[KH_STAR_SMALL - 0.03], fits[KH_STAR_SMALL + 0.03]
    assert below.growth_rate > 0 > above.growth_rate
    assert abs(below.angle - 0.161) < 0.02 and abs(above.angle - 0.161) < 0.02
    assert below.residual < 1e-2 and above.residual < 1e-2


@pytest.mark.validation
def test_stiff_flagellum_without_interaction_meets_the_rigid_kh_star():
    """The coupled model's stiff limit: flagellum 100x stiffer (EI, GJ), no body-rod
    interaction, hook 12 segments (flagellum 6, body 60) is the paper's rigid-flagellum
    model of the same discretization (`rigid_flagellum_swimmer`) but for the hook, a
    Kirchhoff rod of length L_H instead of a linear hook at a point. At that model's k_H*
    the coupled orbit's leading multiplier is on the unit circle to 2e-3 (its slope there is
    ~0.39 per unit k_H, so k_H** within ~0.5% of k_H*; the whole search gives +0.1%:
    benchmarks/results_flick_onset_trace.md), and it is the same kind of crossing (a complex
    pair turning as the rigid model's within 0.02 rad per revolution)."""
    from jaxflick import stability
    from jaxflick.params import Flagellum

    fl0 = Flagellum()
    stiff = Flagellum(EI=100 * fl0.EI, GJ=100 * fl0.GJ, EA=fl0.EA, GA=fl0.GA)
    m = F.flick_swimmer(
        flagellum=stiff,
        motor=Motor(2000e-21),
        n_hook=12,
        n_flagellum=6,
        n_body=60,
        interaction=False,
    )
    rigid = stability.critical_kh(F.rigid_flagellum_swimmer(m))
    fl = F.floquet(F.with_k_h(m, float(rigid.k_h)))
    rho = float(fl.spectral_radius)
    turn = abs(np.angle(complex(rigid.multipliers[0])))
    print(
        f"rigid k_H* {float(rigid.k_h):.4f}: coupled max|mu| {rho:.5f}, angle {float(fl.angle):.4f}"
        f" vs {turn:.4f}"
    )
    assert abs(rho - 1.0) < 2e-3
    assert abs(float(fl.angle) - turn) < 0.02
