"""Hook (Kirchhoff rod, Eq 3): exact solution, order, inverse map, linear response, inputs.

Tolerances are stated at each assertion.

Also: validation against an independent SciPy integration of a lab-frame ODE, autodiff and
transformation consistency, and the long studies (slow). Beside it: test_hook_euler (the
Euler/Greenhill criterion derived independently), test_hook_linear (Appendix A's linear
response and Fig 7's force effect)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import central_difference, convergence_order
from scipy.integrate import solve_ivp

from jaxflick import hook
from jaxflick.params import Hook


def test_exact_solution_grid():
    """ODE end tangent == Rodrigues rotation (F=0, gamma=1), k_h in [0.1, 2], m in [0, 0.5].

    Tolerance 1e-8 (max abs component error); n_steps=1024 gives about 5e-10 at k_h = 0.1
    (1/k_h = 10 rad of rotation), where the RK4 error is largest.
    """
    k = jnp.array([0.1, 0.15, 0.25, 0.4, 0.7, 1.0, 1.5, 2.0])
    m = jnp.linspace(0.0, 0.5, 6)
    K, Mg = jnp.meshgrid(k, m, indexing="ij")
    for sign in (1.0, -1.0):
        sol = hook.solve(K, Mg, motor_sign=sign, n_steps=1024, n_save=2)
        exact = hook.exact_end_direction(K, jnp.stack([0 * Mg, Mg], -1), sign)
        err = float(jnp.max(jnp.abs(sol.d3[..., -1, :] - exact)))
        print(f"motor_sign={sign:+.0f}: max |d3_ode - d3_exact| = {err:.2e}")
        assert err < 1e-8
        # End angles from the ODE agree with those of the exact direction (m > 0 only).
        th, ph = hook.end_angles(K[:, 1:], Mg[:, 1:], motor_sign=sign, n_steps=1024)
        th_e, ph_e = hook.angles_from_direction(exact[:, 1:])
        assert float(jnp.max(jnp.abs(th - th_e))) < 1e-8
        assert float(jnp.max(jnp.abs(ph - ph_e))) < 1e-7  # phi = atan2, |d_perp| >= 0.08


def test_frames_orthonormal_and_centreline():
    """Frames stay orthonormal (RK4 drift < 1e-10 at n=512, 1/k_h=3) and x' = d3 (x(0)=0)."""
    sol = hook.solve(1 / 3, 0.4, force=(0.5, -0.2, 0.3), gamma=0.7, n_steps=512, n_save=65)
    D = sol.frames
    gram = jnp.einsum("kij,klj->kil", D, D)
    assert float(jnp.max(jnp.abs(gram - jnp.eye(3)))) < 1e-10
    assert float(jnp.max(jnp.abs(jnp.linalg.det(D) - 1.0))) < 1e-10
    np.testing.assert_allclose(sol.x[0], 0.0, atol=0)
    # trapezoid integral of d3 reproduces x to O(h^2) with h = 1/64: tol 1e-3
    xt = jnp.concatenate([jnp.zeros((1, 3)), jnp.cumsum(0.5 * (sol.d3[1:] + sol.d3[:-1]), 0) / 64])
    assert float(jnp.max(jnp.abs(xt - sol.x))) < 1e-3


def test_rk4_order():
    """Observed order of the RK4 integration, regression over n_steps in {32..256}: 4 +- 0.15."""
    k, m = 0.25, 0.5
    exact = hook.exact_end_direction(k, m)
    ns = [32, 64, 128, 256]
    errs = [
        float(jnp.max(jnp.abs(hook.solve(k, m, n_steps=n, n_save=2).d3[-1] - exact))) for n in ns
    ]
    order = convergence_order([1 / n for n in ns], errs)
    print("RK4 errors", errs, "observed order", order)
    assert abs(order - 4.0) < 0.15


@pytest.mark.validation
def test_phi_limit_at_m0():
    """At m = 0 (d3 = x) phi is the m->0+ limit; for gamma=1, F=0 it is motor_sign/(2 k_h).

    Tolerance 1e-9 (RK4 error of the forward sensitivity); also phi(m) -> phi(0) as m -> 0.
    """
    for k in (0.2, 0.5, 1.3):
        for sign in (1.0, -1.0):
            th, ph = hook.end_angles(k, 0.0, motor_sign=sign)
            assert float(th) == 0.0
            assert abs(float(ph) - sign / (2 * k)) < 1e-9
            _, ph_small = hook.end_angles(k, 1e-4, motor_sign=sign)
            assert abs(float(ph_small) - float(ph)) < 1e-6  # phi - phi(0) = O(m^2)
    g = jax.grad(lambda m: hook.end_angles(0.5, m)[1])(0.0)
    assert np.isfinite(float(g))


def test_exact_bending_torque_round_trip():
    """exact_bending_torque inverts exact_end_direction: |m - m_back| < 1e-10 over a grid."""
    for sign in (1.0, -1.0):
        for k in (0.35, 0.6, 1.0, 2.0):
            mv = jnp.array([[0.0, 0.3], [0.2, -0.1], [-0.4, 0.25], [0.05, 0.0], [0.0, 0.0]])
            r = hook.exact_end_direction(k, mv, sign)
            back = hook.exact_bending_torque(k, r, sign)
            err = float(jnp.max(jnp.abs(back - mv)))
            assert err < 1e-10, (k, sign, err)
            r2 = hook.exact_end_direction(k, back, sign)
            assert float(jnp.max(jnp.abs(r2 - r))) < 1e-12


@pytest.mark.validation
def test_exact_bending_torque_gradient():
    """Implicit derivative d m / d r and d m / d k_h match central differences to 1e-6 (rel)."""
    k0 = 0.6
    r0 = hook.exact_end_direction(k0, jnp.array([0.15, 0.3]))
    v = jnp.array([0.0, 0.3, -0.2])
    jac = jax.jacfwd(lambda r: hook.exact_bending_torque(k0, r))(r0)
    fd = np.asarray(
        [central_difference(lambda t: np.asarray(hook.exact_bending_torque(k0, r0 + t * v)), 0.0)]
    )[0]
    np.testing.assert_allclose(np.asarray(jac @ v), fd, rtol=1e-6, atol=1e-8)
    gk = jax.jacrev(lambda k: hook.exact_bending_torque(k, r0))(k0)
    fdk = central_difference(lambda k: np.asarray(hook.exact_bending_torque(k, r0)), k0)
    np.testing.assert_allclose(np.asarray(gk), fdk, rtol=1e-6, atol=1e-8)


@pytest.mark.validation
def test_linear_response_anchored_beta_phi():
    """Anchored fit: beta_phi = phi(0+) = 0.5/k_h (closed form) to 1e-9; vmappable over k_h."""
    k = jnp.array([0.4, 0.7, 1.0, 2.0])
    a_t, a_p, b_p = hook.linear_response(k)
    np.testing.assert_allclose(np.asarray(b_p), 0.5 / np.asarray(k), rtol=0, atol=1e-9)
    vm = jax.vmap(hook.linear_response)(k)
    for x, y in zip(vm, (a_t, a_p, b_p)):
        np.testing.assert_allclose(np.asarray(x), np.asarray(y), rtol=1e-12, atol=1e-14)
    # Small-m closed form: theta ~ 2 m sin(1/(2 k_h)); the fitted slope over [0, 0.5] is close
    # to it (tolerance 5%: the line also absorbs the O(m^3) curvature).
    np.testing.assert_allclose(np.asarray(a_t), 2 * np.sin(0.5 / np.asarray(k)), rtol=0.05)
    # Free-intercept fit underestimates beta_phi (phi is even in m): strictly below 0.5/k_h.
    _, _, b_free = hook.linear_response(k, fit="free")
    assert bool(jnp.all(b_free < b_p))


@pytest.mark.parametrize(
    "kwargs, word",
    [
        (dict(k_h=0.0, m=0.1), "k_h"),
        (dict(k_h=-1.0, m=0.1), "k_h"),
        (dict(k_h=float("nan"), m=0.1), "k_h"),
        (dict(k_h=0.5, m=float("nan")), "m"),
        (dict(k_h=0.5, m=0.1, gamma=0.0), "gamma"),
        (dict(k_h=0.5, m=0.1, gamma=-2.0), "gamma"),
        (dict(k_h=0.5, m=0.1, force=(1.0, 0.0)), "force"),
        (dict(k_h=0.5, m=0.1, force=(1.0, float("nan"), 0.0)), "force"),
        (dict(k_h=0.5, m=0.1, motor_sign=0.5), "motor_sign"),
        (dict(k_h=0.5, m=0.1, n_steps=0), "n_steps"),
        (dict(k_h=0.5, m=0.1, solver="rk5"), "solver"),
    ],
)
def test_bad_input_raises(kwargs, word):
    """Bad arguments raise ValueError naming the argument (before tracing)."""
    k_h, m = kwargs.pop("k_h"), kwargs.pop("m")
    for f in (hook.end_angles, hook.solve):
        with pytest.raises(ValueError, match=word):
            f(k_h, m, **kwargs)


def test_a_failed_integration_has_a_result_code_or_raises():
    """tsit5 capped at 64 n_steps steps: code 1 where k_h = 0.05 needs more, 0 at k_h = 0.5
    (throw=False), or an error with the reason (throw=True, same shapes)."""
    kw = dict(solver="tsit5", n_steps=1, rtol=1e-10, atol=1e-10, n_save=3)
    k = jnp.array([0.05, 0.5])
    assert np.asarray(hook.solve(k, 0.8, throw=False, **kw).result).tolist() == [1, 0]
    assert "max_steps" in hook.SOLVE_RESULTS[1]
    with pytest.raises(Exception, match="max_steps"):
        jax.block_until_ready(hook.solve(k, 0.8, **kw).x)
    with pytest.raises(ValueError, match="throw"):
        hook.solve(0.4, 0.35, throw=1)


def test_bad_input_other_entry_points():
    """exact_*, linear_response and paper_coefficients validate too."""
    with pytest.raises(ValueError, match="k_h"):
        hook.exact_end_direction(-0.5, 0.1)
    with pytest.raises(ValueError, match="m"):
        hook.exact_end_direction(0.5, jnp.zeros(3))
    with pytest.raises(ValueError, match="direction"):
        hook.exact_bending_torque(0.5, jnp.zeros(2))
    with pytest.raises(ValueError, match="k_h"):
        hook.linear_response(0.0)
    with pytest.raises(ValueError, match="fit"):
        hook.linear_response(0.5, fit="cubic")
    with pytest.raises(ValueError, match="m_max"):
        hook.linear_response(0.5, m_max=-0.1)
    with pytest.raises(ValueError, match="k_h"):
        hook.paper_coefficients(float("nan"))


def test_scan_rk4_equals_diffrax_rk4():
    """The lax.scan RK4 (default) and diffrax with the same RK4 tableau agree to 1e-13.

    (end_angles shares the integrator `_integrate`; the benchmark also compares them.)
    """
    kw = dict(force=(0.3, -0.2, 0.5), gamma=0.8, n_steps=64)
    a = hook.solve(0.4, 0.35, n_save=9, **kw)
    b = hook.solve(0.4, 0.35, n_save=9, solver="diffrax_rk4", **kw)
    for x, y in ((a.x, b.x), (a.frames, b.frames), (a.kappa, b.kappa)):
        np.testing.assert_allclose(np.asarray(x), np.asarray(y), rtol=0, atol=1e-13)


def test_exact_bending_torque_large_deflection():
    """Round trip up to the fold of the exact map; beyond it a clear error is raised.

    theta_fold(k_h) from `exact_fold` is checked against the ray formula and the map.
    Directions with theta up to theta_fold - 3 deg (any phi) invert to |r - r_back| < 1e-10.
    """

    def dirn(th, ph):
        return jnp.array([np.cos(th), np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph)])

    ks = jnp.array([0.35, 0.5, 1.0, 2.0])
    th_f, m_f = hook.exact_fold(ks)
    print("theta_fold (deg):", np.degrees(np.asarray(th_f)).round(2))
    for k, tf, mf in zip(np.asarray(ks), np.asarray(th_f), np.asarray(m_f)):
        d = hook.exact_end_direction(k, jnp.array([0.0, mf]))
        assert abs(float(hook.angles_from_direction(d)[0]) - tf) < 1e-9
        for dm in (0.97, 1.03):  # a maximum along the ray
            d2 = hook.exact_end_direction(k, jnp.array([0.0, dm * mf]))
            assert float(hook.angles_from_direction(d2)[0]) < tf
        for ph in (0.0, 1.6, 3.5, 5.2):
            th = min(tf - np.radians(3.0), np.radians(150.0))
            r = dirn(th, ph)
            back = hook.exact_bending_torque(k, r)
            assert float(jnp.max(jnp.abs(hook.exact_end_direction(k, back) - r))) < 1e-10
            assert float(jnp.linalg.norm(back)) <= mf
    with pytest.raises(Exception, match="fold"):
        hook.exact_bending_torque(0.35, dirn(float(th_f[0]) + 0.1, 0.3))


@pytest.mark.validation
def test_linear_response_gradient():
    """d(alpha_theta, alpha_phi, beta_phi)/dk_h (forward mode) vs central FD: rel 1e-6."""
    k0 = 0.6
    f = lambda k: jnp.stack(hook.linear_response(k, n_fit=11))
    # forward mode (what a Newton iteration on k_h uses); reverse mode through the same
    # integration is checked on end_angles below (against SciPy)
    jf = jax.jacfwd(f)(k0)
    fd = central_difference(lambda k: np.asarray(f(k)), k0)
    np.testing.assert_allclose(np.asarray(jf), fd, rtol=1e-6, atol=1e-9)


def test_deflection_bad_input():
    """The SI wrapper validates its inputs (hook type, finiteness, shapes)."""

    with pytest.raises(ValueError, match="hook"):
        hook.deflection("not a hook", 2e-18, 1e-18)
    with pytest.raises(ValueError, match="motor_torque"):
        hook.deflection(Hook(), float("nan"), 1e-18)
    with pytest.raises(ValueError, match="bending_torque"):
        hook.deflection(Hook(), 2e-18, jnp.zeros(3))
    with pytest.raises(ValueError, match="force"):
        hook.deflection(Hook(), 2e-18, 1e-18, force=(1e-12, 0.0))
    with pytest.raises(ValueError, match="direction"):
        hook.exact_bending_torque(0.5, jnp.array([-1.0, 0.0, 0.0]))


def test_motor_sign_symmetry():
    """Reversing the motor keeps theta and negates phi (Eq 5's sgn(M_M); z-mirror symmetry).

    Exact for F = 0 (and for F with F_z -> -F_z): tolerance 1e-12.
    """
    for k, m in ((0.5, 0.3), (1.2, 0.45), (0.35, 0.1)):
        t1, p1 = hook.end_angles(k, m, motor_sign=1.0)
        t2, p2 = hook.end_angles(k, m, motor_sign=-1.0)
        assert abs(float(t1 - t2)) < 1e-12 and abs(float(p1 + p2)) < 1e-12


def test_phi_limit_false_matches_away_from_theta_zero():
    """phi_limit=False gives the same angles where theta > 0 (1e-13) and phi = 0 at m = 0."""
    k = jnp.array([0.4, 0.8, 1.6])
    m = jnp.array([0.3, 0.1, 0.0])
    a = hook.end_angles(k, m)
    b = hook.end_angles(k, m, phi_limit=False)
    np.testing.assert_allclose(np.asarray(a)[:, :2], np.asarray(b)[:, :2], rtol=0, atol=1e-13)
    assert float(b[1][2]) == 0.0 and float(b[0][2]) == 0.0
    with pytest.raises(ValueError, match="phi_limit"):
        hook.end_angles(0.5, 0.1, phi_limit="yes")


def _lab_rhs(s, y, F, gamma):
    M, d1, d2, d3 = y[0:3], y[3:6], y[6:9], y[9:12]
    # Eq 1 inverted (unit EI): kappa = (M.d1) d1 + (M.d2) d2 + (M.d3 / gamma) d3
    kap = np.dot(M, d1) * d1 + np.dot(M, d2) * d2 + np.dot(M, d3) / gamma * d3
    dM = -np.cross(d3, F)  # Eq 2: M' + d3 x F = 0, F' = 0
    return np.concatenate([dM, np.cross(kap, d1), np.cross(kap, d2), np.cross(kap, d3), d3])


def _scipy_end(k_h, m, F, gamma, sign=1.0):
    M0 = np.array([sign, 0.0, m]) / k_h
    y0 = np.concatenate([M0, [0, 1, 0], [0, 0, 1], [1, 0, 0], [0, 0, 0]])
    sol = solve_ivp(
        _lab_rhs,
        (0, 1),
        y0,
        args=(np.asarray(F, float), gamma),
        method="DOP853",
        rtol=1e-12,
        atol=1e-13,
    )
    return sol.y[9:12, -1], sol.y[12:15, -1]


CASES = [
    (0.5, 0.3, (0.0, 0.0, 0.0), 0.6, 1.0),
    (0.4, 0.2, (0.1, 0.0, 0.08), 1.0, 1.0),
    (0.7, 0.45, (-2.0, 0.5, 1.5), 1.7, -1.0),
    (1 / 3, 0.5, (1.0, -0.3, 0.8), 0.8, 1.0),
    (1.5, 0.1, (3.0, 0.0, -2.0), 2.5, -1.0),
]


@pytest.mark.parametrize("k_h, m, F, gamma, sign", CASES)
def test_against_scipy_lab_frame(k_h, m, F, gamma, sign):
    """gamma != 1, F != 0: d3(L_H) and x(L_H) equal SciPy DOP853 (rtol 1e-12) to 1e-7.

    RK4 with n_steps = 1024 and Tsit5 at rtol = 1e-11 both; measured errors ~1e-11.
    """
    d3_ref, x_ref = _scipy_end(k_h, m, F, gamma, sign)
    for solver, kw in (("rk4", dict(n_steps=1024)), ("tsit5", dict(rtol=1e-11, atol=1e-13))):
        sol = hook.solve(
            k_h, m, force=F, gamma=gamma, motor_sign=sign, n_save=2, solver=solver, **kw
        )
        e_d = float(np.max(np.abs(np.asarray(sol.d3[-1]) - d3_ref)))
        e_x = float(np.max(np.abs(np.asarray(sol.x[-1]) - x_ref)))
        print(f"{solver}: |d3 - scipy| = {e_d:.1e}, |x - scipy| = {e_x:.1e}")
        assert e_d < 1e-7 and e_x < 1e-7
        th, ph = hook.end_angles(k_h, m, force=F, gamma=gamma, motor_sign=sign, solver=solver, **kw)
        th_r, ph_r = hook.angles_from_direction(jnp.asarray(d3_ref))
        assert abs(float(th - th_r)) < 1e-7 and abs(float(ph - ph_r)) < 1e-7


# ---------------------------------------------------------------------------------------------
# Autodiff and transformation consistency
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("force, gamma", [((0.0, 0.0, 0.0), 1.0), ((0.4, -0.1, 0.3), 0.7)])
@pytest.mark.validation
def test_end_angles_gradients_vs_central_differences(force, gamma):
    """d(theta, phi)/d(k_h, m) by reverse and forward mode vs central differences: rel 1e-6."""
    k0, m0 = 0.45, 0.3

    def f(k, m):
        return jnp.stack(hook.end_angles(k, m, force=force, gamma=gamma))

    jk, jm = jax.jacrev(f, argnums=(0, 1))(k0, m0)
    fk, fm = jax.jacfwd(f, argnums=(0, 1))(k0, m0)
    fd_k = central_difference(lambda k: np.asarray(f(k, m0)), k0)
    fd_m = central_difference(lambda m: np.asarray(f(k0, m)), m0)
    np.testing.assert_allclose(np.asarray(jk), fd_k, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(np.asarray(jm), fd_m, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(np.asarray(fk), np.asarray(jk), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(np.asarray(fm), np.asarray(jm), rtol=1e-10, atol=1e-12)


def test_jit_equals_disable_jit():
    """Jitted and un-jitted (jax.disable_jit) end angles agree to 1e-12 (n_steps = 8)."""
    a = hook.end_angles(0.5, 0.3, force=(0.2, 0.0, 0.1), gamma=0.8, n_steps=8)
    with jax.disable_jit():
        b = hook.end_angles(0.5, 0.3, force=(0.2, 0.0, 0.1), gamma=0.8, n_steps=8)
    np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-12, atol=1e-14)


def test_vmap_equals_loop_and_broadcast():
    """jax.vmap over (k_h, m) and array broadcasting equal a Python loop to 1e-13."""
    ks = jnp.array([0.3, 0.6, 1.1])
    ms = jnp.array([0.0, 0.2, 0.5])
    v = jax.vmap(lambda k, m: hook.end_angles(k, m))(ks, ms)
    b = hook.end_angles(ks, ms)
    loop = np.array([[float(x) for x in hook.end_angles(k, m)] for k, m in zip(ks, ms)]).T
    np.testing.assert_allclose(np.asarray(v), loop, rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(np.asarray(b), loop, rtol=1e-13, atol=1e-14)


def test_no_retrace_on_new_values():
    """New parameter values reuse the compiled end_angles (parameters are traced leaves)."""
    from jaxflick.hook import _rod

    hook.end_angles(0.5, 0.1)
    n0 = _rod._end_angles_jit._cache_size()
    hook.end_angles(0.7, 0.2, gamma=1.3, force=(0.1, 0.0, 0.0))
    assert _rod._end_angles_jit._cache_size() == n0


@pytest.mark.slow
def test_exact_grid_high_resolution():
    """n_steps = 8192: ODE vs exact to 1e-12 on a 20 x 11 grid, k_h in [0.1, 2], m in [0, 0.5]."""
    K, M = np.meshgrid(np.linspace(0.1, 2.0, 20), np.linspace(0.0, 0.5, 11), indexing="ij")
    d = hook.solve(K, M, n_steps=8192, n_save=2).d3[..., -1, :]
    e = hook.exact_end_direction(K, jnp.stack([0 * M, M], -1))
    err = float(jnp.max(jnp.abs(d - e)))
    print("max error at n_steps = 8192:", err)
    assert err < 1e-12


@pytest.mark.validation
def test_rk4_order_of_the_phi_limit():
    """The forward sensitivity (phi at m = 0) also converges at order 4 +- 0.15."""
    k = 0.2
    ns = [16, 32, 64, 128]
    errs = [abs(float(hook.end_angles(k, 0.0, n_steps=n)[1]) - 1 / (2 * k)) for n in ns]
    # phi(0) = 1/(2k) is exact here only up to the sensitivity's own RK4 error
    order = convergence_order([1 / n for n in ns], errs)
    print("phi(0) errors", errs, "order", order)
    assert abs(order - 4.0) < 0.15


@pytest.mark.slow
def test_tsit5_gradient_vs_central_differences():
    """Reverse-mode gradient through adaptive Tsit5 vs central differences: rel 1e-5."""
    kw = dict(force=(0.3, 0.0, 0.2), gamma=0.8, solver="tsit5", rtol=1e-12, atol=1e-14)
    g = jax.grad(lambda k: hook.end_angles(k, 0.3, **kw)[0])(0.6)
    fd = central_difference(lambda k: float(hook.end_angles(k, 0.3, **kw)[0]), 0.6)
    assert abs(float(g) - fd) < 1e-5 * abs(fd)
