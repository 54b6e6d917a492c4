"""The rod's linearly implicit stepper (jaxflick.rod.rosenbrock_solve): second order with lagged
auxiliary matrices."""

import jax
import jax.numpy as jnp
import numpy as np

import jaxflick  # noqa: F401  (float64)
from jaxflick import rod as R


def test_ros2_with_lagged_aux_is_second_order():
    """`rosenbrock_solve` with `aux` (state-dependent data of f evaluated at the stage point and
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
            ys, _ = R.rosenbrock_solve(
                lambda t, y, a: -a * y,
                0.0,
                jnp.array([1.0]),
                ts,
                aux=lambda y: 1.0 + y**2,
                derivs=lambda t, y, a: (-a * y, 0.0 * y, jnp.diag(-a)),
                **kw,
            )
        else:
            ys, _ = R.rosenbrock_solve(
                lambda t, y: -(1 + y**2) * y, 0.0, jnp.array([1.0]), ts, **kw
            )
        return ys[-1, 0]

    hs = np.array([0.1, 0.05, 0.025])
    out = np.array([solve(jnp.asarray(h)) for h in hs])  # (3, 2): lagged, not lagged
    for j, name in enumerate(("lagged", "exact")):
        errs = np.abs(out[:, j] - exact(1.0))
        order = np.polyfit(np.log(hs), np.log(errs), 1)[0]
        print(name, errs, "order", order)
        assert abs(order - 2.0) < 0.3


def _forced_decay(t, y0=2.0):
    """y' = -y + cos t: y = (cos t + sin t) / 2 + (y0 - 1/2) e^{-t}."""
    return 0.5 * (np.cos(t) + np.sin(t)) + (y0 - 0.5) * np.exp(-t)


def test_ros34pw2_is_third_order_for_any_jacobian():
    """ROS34PW2 with fixed steps on y' = -y (1 + y^2 / 4) + cos t (non-autonomous, f_t used;
    reference: ROS34PW2 at h / 16 against the linear case's closed form checked below) and
    on y' = -y + cos t (closed form `_forced_decay`): errors fall 8x per halving (fitted
    order within 0.3 of 3) with the exact Jacobian and with W-method Jacobians (0 and 2x the
    exact one); ROS2 on the same problem is second order."""
    kw = dict(rtol=1e3, atol=1e3, max_steps=10_000)
    ts = jnp.asarray([2.0])

    def run(h, scale, method, nonlinear):
        def f(t, y):
            return -y * (1 + nonlinear * y**2 / 4) + jnp.cos(t)

        def jac(t, y):
            return scale * jax.jacfwd(f, argnums=1)(t, y)

        ys, _ = R.rosenbrock_solve(
            f, 0.0, jnp.array([2.0]), ts, dt0=h, dt_max=h, jac=jac, method=method, **kw
        )
        return ys[-1, 0]

    solve = jax.jit(run, static_argnums=(1, 2, 3))
    for nonlinear in (0.0, 1.0):
        for method, scale, want in (
            ("ros34pw2", 1.0, 3.0),
            ("ros34pw2", 0.0, 3.0),
            ("ros34pw2", 2.0, 3.0),
            ("ros2", 1.0, 2.0),
        ):
            # steps in each method's asymptotic range (ROS2's error constant is larger)
            hs = np.array([0.1, 0.05, 0.025]) / (2 if method == "ros2" else 1)
            if nonlinear:
                exact = float(solve(jnp.asarray(0.025 / 16), 1.0, "ros34pw2", nonlinear))
            else:
                exact = _forced_decay(2.0)
            errs = np.array([abs(float(solve(jnp.asarray(h), scale, method, nonlinear)) - exact)
                             for h in hs])  # fmt: skip
            order = np.polyfit(np.log(hs), np.log(errs), 1)[0]
            print(method, scale, nonlinear, errs, "order", order)
            assert abs(order - want) < 0.3, (method, scale, nonlinear, order)


def test_ros34pw2_adaptive_on_a_stiff_problem_and_with_aux():
    """y' = -1e8 (y - cos t) - sin t, y(0) = 1 (exact y = cos t; stiffness 1e8): adaptive
    ROS34PW2 at rtol = atol = 1e-6 over [0, 3] is L-stable (steps set by accuracy, not by
    the 1e-8 s time scale: < 200 steps) and accurate (1e-5); the same run with f's
    coefficient passed through `aux` (evaluated at every stage point) gives the same states
    to 1e-12; a bad `method` is refused by name."""
    lam = 1e8
    ts = jnp.linspace(0.5, 3.0, 6)
    kw = dict(rtol=1e-6, atol=1e-6, dt0=1e-3, method="ros34pw2")
    ys, st = R.rosenbrock_solve(
        lambda t, y: -lam * (y - jnp.cos(t)) - jnp.sin(t), 0.0, jnp.array([1.0]), ts, **kw
    )
    assert int(st["accepted"]) < 200
    np.testing.assert_allclose(np.asarray(ys[:, 0]), np.cos(np.asarray(ts)), atol=1e-5)
    ya, _ = R.rosenbrock_solve(
        lambda t, y, a: -a * (y - jnp.cos(t)) - jnp.sin(t),
        0.0,
        jnp.array([1.0]),
        ts,
        aux=lambda y: lam + 0.0 * y[0],
        derivs=lambda t, y, a: (-a * (y - jnp.cos(t)) - jnp.sin(t),
                                -a * jnp.sin(t) - jnp.cos(t) + 0 * y, jnp.diag(-a + 0 * y)),
        **kw,
    )  # fmt: skip
    np.testing.assert_allclose(np.asarray(ya), np.asarray(ys), rtol=0, atol=1e-12)
    try:
        R.rosenbrock_solve(lambda t, y: -y, 0.0, jnp.array([1.0]), ts, rtol=1e-3, atol=1e-3,
                           dt0=1e-3, method="ros3")  # fmt: skip
    except ValueError as err:
        assert "method" in str(err) and "ros34pw2" in str(err)
    else:
        raise AssertionError("method='ros3' accepted")


def test_ros34pw2_tableau_order_conditions():
    """The ROS34PW2 coefficients satisfy the W-method conditions of order 1-2 and the
    Rosenbrock conditions of order 3 (Hairer & Wanner II, Table 7.1, beta_ij = alpha_ij +
    gamma_ij), the embedded weights those of order 1-2, and b_i = alpha_4i + gamma_4i (stiffly
    accurate)."""
    from jaxflick.rod._stepper import ROS34PW2 as T

    a = np.pad(np.array(T["alpha"]), ((0, 0), (0, 1)))
    g = np.pad(np.array(T["gammas"]), ((0, 0), (0, 1))) + T["gamma"] * np.eye(4)
    b, bh = np.array(T["b"]), np.array(T["bhat"])
    beta = a + g
    al, be = a.sum(1), (beta - np.diag(np.diag(beta))).sum(1)  # alpha_i, beta'_i
    gam = T["gamma"]
    for w in (b, bh):
        assert abs(w.sum() - 1) < 1e-14  # order 1
        assert abs(w @ (be + gam) - 0.5) < 1e-14  # order 2: sum b_i beta_i = 1/2
        assert abs(w @ al - 0.5) < 1e-14  # order 2 for any J: sum b_i alpha_i = 1/2
    assert abs(b @ al**2 - 1 / 3) < 1e-14  # order 3
    assert abs(b @ (beta @ (be + gam)) - 1 / 6) < 1e-14  # order 3: sum b beta_ij beta_j
    np.testing.assert_allclose(b, a[3] + g[3], atol=1e-14)


def test_ros34pw2_reverse_mode_gradient_matches_finite_differences():
    """With `loop="scan"` the ROS34PW2 steps are differentiable in reverse mode: d y(1) / d a
    of y' = -a y + cos t (fixed steps) by `jax.grad` equals the central difference of the
    same discrete scheme (relative 1e-7)."""
    ts = jnp.asarray([1.0])
    kw = dict(rtol=1e3, atol=1e3, dt0=0.1, dt_max=0.1, max_steps=12, method="ros34pw2")

    def end(a):
        ys, _ = R.rosenbrock_solve(
            lambda t, y: -a * y + jnp.cos(t), 0.0, jnp.array([2.0]), ts, loop="scan", **kw
        )
        return ys[-1, 0]

    g = float(jax.grad(end)(1.3))
    d = 1e-6
    fd = float((end(1.3 + d) - end(1.3 - d)) / (2 * d))
    assert abs(g - fd) < 1e-7 * abs(fd)


def test_rounded_penalty_onset_is_stepped_over_and_pi_control_damps_rejections():
    """A particle driven at unit speed into a penalty wall, y' = 1 - K r(y - 1) (K = 1e6; r
    = `flick.contact_ramp`), rests where K r = 1. With the kinked r = max(0, z) every step
    across the kink takes the stiffness K explicitly (it is not in the step's J): the
    linearly implicit steppers pay for it: ROS2 needs > 10^4 attempts for 3 time units,
    ROS34PW2 over twice what it needs with the onset rounded over w = 1e-5 (10x the resting
    overlap 1/K), where both take < 400 attempts and rest at r = 1/K to 1e-9. On van der
    Pol (mu = 10, ROS34PW2, rtol 1e-3) the PI controller rejects fewer attempts than the
    elementary one for about as many accepted steps (module doc)."""
    from jaxflick.flick import contact_ramp

    K, ts = 1e6, jnp.array([1.5, 3.0])
    kw = dict(rtol=1e-4, atol=1e-4, dt0=1e-3, max_steps=200_000)
    for method in ("ros2", "ros34pw2"):
        attempts = {}
        for w in (0.0, 1e-5):
            f = lambda t, y: 1.0 - K * contact_ramp(y - 1.0, w)  # noqa: E731
            ys, st = R.rosenbrock_solve(f, 0.0, jnp.array([0.0]), ts, method=method, **kw)
            attempts[w] = int(st["accepted"]) + int(st["rejected"])
        r = np.asarray(contact_ramp(ys[:, 0] - 1.0, 1e-5))
        np.testing.assert_allclose(r, 1.0 / K, rtol=0, atol=1e-9)
        assert attempts[1e-5] < 400, (method, attempts)
        assert attempts[0.0] > (1e4 if method == "ros2" else 2 * attempts[1e-5]), attempts

    def vdp(t, y):
        return jnp.array([y[1], 10.0 * (1 - y[0] ** 2) * y[1] - y[0]])

    runs = {
        c: R.rosenbrock_solve(vdp, 0.0, jnp.array([2.0, 0.0]), jnp.array([20.0]), rtol=1e-3,
                              atol=1e-3, dt0=1e-4, method="ros34pw2", controller=c)
        for c in R.CONTROLLERS
    }  # fmt: skip
    (y_pi, s_pi), (y_i, s_i) = runs["pi"], runs["i"]
    assert int(s_pi["rejected"]) < int(s_i["rejected"])
    assert int(s_pi["accepted"]) < 1.2 * int(s_i["accepted"])
    np.testing.assert_allclose(np.asarray(y_pi), np.asarray(y_i), atol=5e-3)
    try:
        R.rosenbrock_solve(vdp, 0.0, jnp.array([2.0, 0.0]), ts, rtol=1e-3, atol=1e-3,
                           dt0=1e-4, controller="p")  # fmt: skip
    except ValueError as err:
        assert "controller" in str(err) and "pi" in str(err)
    else:
        raise AssertionError("controller='p' accepted")
