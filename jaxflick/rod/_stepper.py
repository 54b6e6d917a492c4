"""Linearly implicit adaptive time stepping: Rosenbrock W-methods with a JAX Jacobian and
embedded error control (Hairer & Wanner, Solving ODEs II, §IV.7): the 2-stage ROS2
(Verwer, Spee, Blom & Hundsdorfer 1999, SIAM J. Sci. Comput. 20, 1456) and the 4-stage,
third-order ROS34PW2 (Rang & Angermann 2005, BIT 45, 761).

For y' = f(t, y), J = df/dy (jax.jacfwd), f_t = df/dt (jax.jvp), gamma = 1 + 1/sqrt(2),
W = I - gamma h J (one LU per attempted step):
    W k1 = h f(t, y) + gamma h^2 f_t
    W k2 = h f(t + h, y + k1) - 2 k1 - gamma h^2 f_t
    y_{n+1} = y + 3/2 k1 + 1/2 k2,   error estimate e = 1/2 (k1 + k2) (vs the embedded
    first-order y + k1).
(error estimate filtered as W^{-1} e, Shampine's device, because the raw estimate does not
vanish on very stiff components). ROS2 is L-stable and second order for any J (a W-method),
so the step is limited by accuracy on the motion, not by the stiff modes.

Step control: e scaled by atol + rtol |y| (RMS); a step with err > 1 is rejected. With k =
(order of the estimate) + 1, the PI controller (`controller="pi"`, ROS34PW2's default;
Gustafsson, Lundh & Soderlind 1988, BIT 28, 270; Hairer, Norsett & Wanner I, §II.4) sets,
after an accepted step,
    h_new = h min(2, max(0.2, (theta / err_n)^{0.7/k} (err_{n-1} / theta)^{0.4/k}))
with theta = 0.9^k (the error the elementary controller settles at, so both take the same
steps where the error is smooth) and err_{n-1} the previous accepted step's (floored at
1e-4; theta if that step was cut short by dt_max or a save time), without growth on the step
after a rejection; after a rejected one h_new = h max(0.2, 0.9 err^{-1/k}). The elementary
controller (`"i"`): h_new = h min(2, max(0.2, 0.9 err^{-1/k})) after either; at the accuracy
limit it alternates accepted and rejected attempts (each accepted step grows h until the
next is rejected), which the PI term damps; it is ROS2's default, since under the PI
controller ROS2's forward swimmer runs take more accepted steps for the same rtol
(benchmarks/results_flick_steps.md). After each accepted step `project` (e.g. quaternion
renormalization) is applied.

ROS34PW2 (`method="ros34pw2"`), s = 4 stages in the form of Hairer & Wanner (7.4), W = I -
gamma h J:
    W k_i = h f(t + a_i h, y + sum_{j<i} alpha_ij k_j) + h J sum_{j<i} gamma_ij k_j
            + g_i h^2 f_t,   a_i = sum_j alpha_ij, g_i = gamma + sum_{j<i} gamma_ij,
    y_{n+1} = y + sum b_i k_i, error estimate e = sum (b_i - bhat_i) k_i (filtered as above).
Third order for any J (a W-method), L-stable and stiffly accurate; its embedded method is
second order, so the step is controlled by a second-order error (h ~ err^{1/3}) where
ROS2's is controlled by a first-order one: it needs far fewer steps, each with three more
evaluations of f. Its f is evaluated at the accepted state (no lagged `aux`: a lag would
cost an order). Both are linearly implicit: a stiff term that switches on within a step
(a penalty's kink) is outside the step's J and is taken explicitly, so such right-hand
sides need their kinks rounded (`jaxflick.flick.contact_ramp`).

Two loop forms: `while` (lax.while_loop, stops when done; forward-mode differentiable) and
`scan` (a fixed `max_steps` lax.scan with finished iterations skipped by lax.cond and each
iteration checkpointed, so reverse-mode gradients through the whole time stepping work).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import jax.scipy.linalg as jsl

GAMMA = 1.0 + 1.0 / jnp.sqrt(2.0)

#: ROS34PW2 (Rang & Angermann 2005): gamma, alpha_ij, gamma_ij (i > j), b, bhat; stiffly
#: accurate: b_i = alpha_4i + gamma_4i (gamma_44 = gamma)
ROS34PW2 = dict(
    gamma=0.435866521508459,
    alpha=((0.0, 0.0, 0.0), (0.87173304301691801, 0.0, 0.0),
           (0.84457060015369423, -0.11299064236484185, 0.0), (0.0, 0.0, 1.0)),
    gammas=((0.0, 0.0, 0.0), (-0.87173304301691801, 0.0, 0.0),
            (-0.90338057013044082, 0.054180672388095326, 0.0),
            (0.24212380706095346, -1.2232505839045147, 0.54526025533510214)),
    b=(0.24212380706095346, -1.2232505839045147, 1.5452602553351020, 0.435866521508459),
    bhat=(0.37810903145819369, -0.096042292212423178, 0.5, 0.2179332607542295),
)  # fmt: skip
#: methods of `rosenbrock_solve`: their order of accuracy and of the error estimate
METHODS = {"ros2": (2, 1), "ros34pw2": (3, 2)}
#: step-size controllers of `rosenbrock_solve` (module doc)
CONTROLLERS = ("pi", "i")


def rosenbrock_solve(
    fun,
    t0,
    y0,
    ts,
    *,
    rtol,
    atol,
    dt0,
    dt_max=jnp.inf,
    max_steps=10_000,
    project=None,
    loop="while",
    jac=None,
    derivs=None,
    aux=None,
    method="ros2",
    controller=None,
):
    """Integrate y' = fun(t, y) (flat y) from t0 to ts[-1], saving at increasing `ts` (T,).

    **Arguments:** `fun(t, y) -> (n,)`, `t0`, `y0` (n,), `ts` (T,) with ts[0] >= t0, `rtol`,
    `atol` (scalars or (n,)), `dt0` first trial step, `dt_max`, `max_steps` (attempts),
    `project(y) -> y`, `loop` ("while" or "scan"), `jac(t, y) -> (n, n)` (default jacfwd),
    `derivs(t, y) -> (f, df/dt, J)` (replaces fun's jvp + `jac` at the start of a step, for
    right-hand sides whose f and J share expensive work; see `jaxflick.flick`), `aux(y) ->
    pytree` (expensive state-dependent data of f, e.g. hydrodynamic matrices; then `fun(t,
    y, a)` and `derivs(t, y, a)` take it as a third argument: it is evaluated once per
    attempted step, at the stage point y + k1, and reused for f and J at the start of the
    next step. y_{n+1} - (y_n + k1) = O(h^2) on the non-stiff components, so the lag adds
    O(h^3) to the local error and the method stays second order; with "ros34pw2" it is
    evaluated at every stage point and at each accepted state), `method` ("ros2" or
    "ros34pw2"), `controller` ("pi" or "i"; default None: "pi" for ROS34PW2, "i" for ROS2;
    module doc).
    **Returns:** (ys (T, n), stats dict: accepted, rejected, dt_min, dt_max, hit_max_steps,
    h_next (the step the controller proposes next, to continue a run)).
    """
    if method not in METHODS:
        raise ValueError(f"method = {method!r} invalid; valid: {tuple(METHODS)}")
    if controller is None:
        controller = "pi" if method == "ros34pw2" else "i"
    if controller not in CONTROLLERS:
        raise ValueError(f"controller = {controller!r} invalid; valid: {CONTROLLERS}")
    ts = jnp.asarray(ts, dtype=jnp.float64)
    n = y0.shape[0]
    eye = jnp.eye(n, dtype=y0.dtype)
    if jac is None:
        jac = lambda t, y: jax.jacfwd(fun, argnums=1)(t, y)  # noqa: E731
    proj = (lambda y: y) if project is None else project

    def default_derivs(t, y):
        f0, ft = jax.jvp(lambda tt: fun(tt, y), (t,), (jnp.ones_like(t),))
        return f0, ft, jac(t, y)

    if derivs is None:
        derivs = default_derivs
    # f and (f, df/dt, J) with the state-dependent data they take (None without `aux`)
    if aux is None:
        aux_at, stage_fun, derivs_at = (
            lambda y: None,
            lambda t, y, a: fun(t, y),
            lambda t, y, a: derivs(t, y),
        )
    else:
        aux_at, stage_fun, derivs_at = aux, fun, derivs

    def error_norm(lu, e, y, ynew):
        """Scaled RMS of the embedded estimate e (inf if not finite). Shampine's filter:
        W^{-1} e damps the estimate on the stiff components (whose unfiltered estimate does
        not vanish as h lambda -> -inf)."""
        scale = atol + rtol * jnp.maximum(jnp.abs(y), jnp.abs(ynew))
        err = jnp.sqrt(jnp.mean((jsl.lu_solve(lu, e) / scale) ** 2))
        return jnp.where(jnp.isfinite(err), err, jnp.inf)

    def attempt_ros2(t, y, h, f0, ft, jm):
        lu = jsl.lu_factor(eye - GAMMA * h * jm)
        k1 = jsl.lu_solve(lu, h * f0 + GAMMA * h**2 * ft)
        a1 = aux_at(y + k1)
        f1 = stage_fun(t + h, y + k1, a1)
        k2 = jsl.lu_solve(lu, h * f1 - 2 * k1 - GAMMA * h**2 * ft)
        ynew = y + 1.5 * k1 + 0.5 * k2
        return ynew, error_norm(lu, 0.5 * (k1 + k2), y, ynew), a1

    def attempt_w(t, y, h, f0, ft, jm):
        tab = ROS34PW2
        lu = jsl.lu_factor(eye - tab["gamma"] * h * jm)
        ks = []
        for i in range(len(tab["b"])):
            if i == 0:
                fi = f0
            else:
                yi = y + sum(tab["alpha"][i][j] * ks[j] for j in range(i))
                ti = t + sum(tab["alpha"][i]) * h
                fi = stage_fun(ti, yi, aux_at(yi))
            gi = tab["gamma"] + sum(tab["gammas"][i])
            rhs = h * fi + gi * h**2 * ft
            if i > 0:
                rhs = rhs + h * (jm @ sum(tab["gammas"][i][j] * ks[j] for j in range(i)))
            ks.append(jsl.lu_solve(lu, rhs))
        ynew = y + sum(b * k for b, k in zip(tab["b"], ks))
        e = sum((b - bh) * k for b, bh, k in zip(tab["b"], tab["bhat"], ks))
        return ynew, error_norm(lu, e, y, ynew), None

    attempt = attempt_w if method == "ros34pw2" else attempt_ros2
    k_ctrl = METHODS[method][1] + 1.0
    target = 0.9**k_ctrl  # the error the elementary controller settles at on a smooth problem

    def step_factor(err, ok, err_prev, after_reject):
        """h_new / h from this attempt's scaled error (module doc)."""
        err = jnp.maximum(err, 1e-10)
        elementary = 0.9 * err ** (-1.0 / k_ctrl)
        if controller == "i":
            return jnp.clip(elementary, 0.2, 2.0)
        grow = jnp.where(after_reject, 1.0, 2.0)
        pi = (target / err) ** (0.7 / k_ctrl) * (err_prev / target) ** (0.4 / k_ctrl)
        return jnp.where(ok, jnp.clip(pi, 0.2, grow), jnp.clip(elementary, 0.2, 1.0))

    nsave = ts.shape[0]
    ys0 = jnp.zeros((nsave, n), y0.dtype)
    # save points equal to t0 are recorded immediately
    t0 = jnp.asarray(t0, jnp.float64)
    f0, ft, jm = derivs_at(t0, y0, aux_at(y0))
    init = dict(
        t=t0,
        y=y0,
        h=jnp.asarray(dt0, jnp.float64),
        i=jnp.asarray(0),
        ys=ys0,
        f0=f0,
        ft=ft,
        jm=jm,
        acc=jnp.asarray(0),
        rej=jnp.asarray(0),
        hmin=jnp.asarray(jnp.inf),
        hmax=jnp.asarray(0.0),
        k=jnp.asarray(0),
        err_prev=jnp.asarray(1.0),
        after_reject=jnp.asarray(False),
    )

    def record(c):
        # ts is strictly increasing and every step is clipped to hit the next save time, so
        # at most one save time is reached per accepted step (no loop: reverse-differentiable)
        i = jnp.minimum(c["i"], nsave - 1)
        hit = (c["i"] < nsave) & (c["t"] >= ts[i] - 1e-15 * jnp.abs(ts[-1]))
        ys = jnp.where(hit, c["ys"].at[i].set(c["y"]), c["ys"])
        return dict(c, ys=ys, i=c["i"] + hit.astype(int))

    init = record(init)

    def done(c):
        return c["i"] >= nsave

    def step(c):
        target = ts[jnp.minimum(c["i"], nsave - 1)]
        h = jnp.minimum(jnp.minimum(c["h"], dt_max), target - c["t"])
        ynew, err, a1 = attempt(c["t"], c["y"], h, c["f0"], c["ft"], c["jm"])
        ok = jax.lax.stop_gradient(err) <= 1.0
        # step sizes are not differentiated (gradients are those of the discrete scheme
        # on its accepted step sequence)
        errs = jax.lax.stop_gradient(err)
        fac = step_factor(errs, ok, c["err_prev"], c["after_reject"])
        clipped = h < c["h"]
        hnext = jnp.where(ok & clipped, jnp.maximum(c["h"], h * fac), h * fac)

        def accept(c):
            y = proj(ynew)
            t = jnp.where(h == target - c["t"], target, c["t"] + h)
            f0, ft, jm = derivs_at(t, y, aux_at(y) if a1 is None else a1)
            c = dict(
                c,
                t=t,
                y=y,
                f0=f0,
                ft=ft,
                jm=jm,
                acc=c["acc"] + 1,
                hmin=jnp.minimum(c["hmin"], h),
                hmax=jnp.maximum(c["hmax"], h),
                # a step cut short (dt_max, a save time) says nothing of the error trend
                err_prev=jnp.where(clipped, target, jnp.maximum(errs, 1e-4)),
                after_reject=jnp.asarray(False),
            )
            return record(c)

        def reject(c):
            return dict(c, rej=c["rej"] + 1, after_reject=jnp.asarray(True))

        c = jax.lax.cond(ok, accept, reject, c)
        return dict(c, h=hnext, k=c["k"] + 1)

    if loop == "while":
        out = jax.lax.while_loop(lambda c: (~done(c)) & (c["k"] < max_steps), step, init)
    elif loop == "scan":
        body = jax.checkpoint(lambda c: jax.lax.cond(done(c), lambda c: c, step, c))
        out, _ = jax.lax.scan(lambda c, _: (body(c), None), init, None, length=max_steps)
    else:
        raise ValueError(f"loop = {loop!r} invalid; valid: 'while', 'scan'")
    stats = dict(
        accepted=out["acc"],
        rejected=out["rej"],
        dt_min=out["hmin"],
        dt_max=out["hmax"],
        hit_max_steps=~done(out),
        h_next=out["h"],
    )
    return out["ys"], stats
