"""Time integration of the coupled swimmer (jaxflick.flick.simulate and run_flick).

Fast: two short coupled runs at a small resolution (the stiff limit against
`rigid_trajectory`, the balance along a run). Validation: a stable forward run, the stiff
limit at a finer resolution, stop conditions, per-node quadrature, the coloured elastic
Jacobian. Slow: the full model's stability bracket, the hook resolution study.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxflick  # noqa: F401  (float64)
from jaxflick import flick as F
from jaxflick.params import Flagellum, Fluid, Hook, Motor

FL, FLUID, HOOK = Flagellum(), Fluid(), Hook()
T_MOTOR = 2000e-21


@pytest.mark.validation
def test_stable_forward_run_stiff_hook():
    """k_H = 1 (above k_H*): the hook deflection seeded at 2.9 deg stays below 6 deg over
    1 ms (~1 revolution), steps ~1/40 revolution, balance holds at every saved state."""
    m = F.flick_swimmer(
        n_hook=10,
        n_flagellum=12,
        n_body=100,
        hook_stiffness=F.ConstantStiffness(1.0 * T_MOTOR * 1e-7),
    )
    ts = np.linspace(0, 1e-3, 11)
    sol = F.simulate(m, ts, tilt=0.05)
    hook, _ = F.deflection(m, sol)
    print("hook angle", np.round(hook, 2), "steps", sol.num_steps)
    assert np.max(hook) < 6.0
    assert sol.num_steps < 200
    for t, v in zip(ts, sol.ys):
        assert np.all(F.balance_residual(m, t, v) < 1e-8)


@pytest.mark.slow
def test_full_model_stability_brackets_linearized_k_star():
    """Default resolution, 15 ms (~17 revolutions) from a 2.9 deg hook tilt: at k_H = 0.7
    (above the linearized k_H* = 0.55) the per-millisecond maximum hook angle decays onto an
    orbit (measured 3.2 -> 0.9 deg); at k_H = 0.35 it grows (3.9 -> 5.8 deg). ~2 min."""

    def envelope(k_h):
        r = F.run_flick(k_h, duration=15e-3, n_save=61, cache=False)
        ts, h = r.ts, r.hook_angle
        return [float(np.max(h[(ts >= a) & (ts < a + 1e-3)])) for a in np.arange(0, 15e-3, 1e-3)]

    stable, unstable = envelope(0.7), envelope(0.35)
    print("k_H = 0.7:", np.round(stable, 2), "\nk_H = 0.35:", np.round(unstable, 2))
    assert np.mean(stable[-3:]) < 0.5 * np.mean(stable[:3])  # measured 0.30
    assert np.mean(unstable[-3:]) > 1.2 * np.mean(unstable[:3])  # measured 1.36


@pytest.mark.validation
def test_simulate_stops_where_told():
    """`stop` ends the run at the first saved state where it fires; `stop_time` says when."""
    m = F.flick_swimmer(
        n_hook=10,
        n_flagellum=4,
        n_body=60,
        hook_stiffness=F.ConstantStiffness(1.0 * T_MOTOR * 1e-7),
    )
    ts = np.linspace(0.0, 4e-5, 5)
    sol = F.simulate(m, ts, chunk=3, stop=lambda t, v: t > 1.5e-5)
    assert sol.ys.shape[0] == 3 and sol.ts.shape == (3,)
    assert sol.stop_time == pytest.approx(2e-5)
    full = F.simulate(m, ts, chunk=3)
    assert np.isnan(full.stop_time) and full.ys.shape[0] == 5
    np.testing.assert_allclose(sol.ys, full.ys[:3], rtol=1e-12, atol=1e-15)


@pytest.mark.slow
def test_hook_resolution_study():
    """k_H = 0.25 from a 17 deg hook tilt, 2 ms (the growing wobble before a flick), with 10,
    20 and 40 hook segments (flagellum 12, body 100): the hook and flagellum deflections of
    20 segments are within 3 deg of 40 (measured at 2.2 ms: 24.9 vs 24.6 deg), and 10
    segments within 6 deg. ~4 min."""
    out = {}
    for nh in (10, 20, 40):
        r = F.run_flick(
            0.25, duration=2e-3, n_save=21, resolution=(nh, 12, 100), tilt=0.3, cache=False
        )
        out[nh] = (r.hook_angle, r.flagellum_angle)
        print(
            nh,
            "hook",
            np.round(r.hook_angle[::4], 2),
            "flag",
            np.round(r.flagellum_angle[::4], 2),
        )
    for nh, tol in ((20, 3.0), (10, 6.0)):
        for a, b in zip(out[nh], out[40]):
            assert np.max(np.abs(a - b)) < tol


def _stiff_swimmer(scale, n_hook, n_flagellum, n_body, stretch=True):
    """The swimmer with hook and flagellum `scale` x stiffer than Table I in EI and GJ, and
    in EA and GA if `stretch`."""
    st = scale if stretch else 1.0
    fl = Flagellum(EI=scale * FL.EI, GJ=scale * FL.GJ, EA=st * FL.EA, GA=st * FL.GA)
    return F.flick_swimmer(
        flagellum=fl,
        hook=Hook(EI=scale * HOOK.EI, GJ=scale * HOOK.GJ),
        n_hook=n_hook,
        n_flagellum=n_flagellum,
        n_body=n_body,
        hook_stiffness=F.ConstantStiffness(scale * HOOK.EI),
    )


def _compare_with_rigid(m, sol, i0):
    """Coupled run vs the rigid swimmer carried over the same window from the same state
    (`rigid_trajectory`: same shape, pose and motor angle at ts[i0]): ratios of the net
    displacement of the hook base and of the motor angle turned, and the angle (rad)
    between the two final body orientations."""
    ts, ys = sol.ts, sol.ys
    rig = F.rigid_trajectory(m, ys[i0], ts[-1] - ts[i0], 16)
    d_sim = (ys[-1, :3] - ys[i0, :3]) * 1e-6
    d_rig = np.asarray(rig.position[-1]) - ys[i0, :3] * 1e-6
    speed = np.linalg.norm(d_sim) / np.linalg.norm(d_rig)
    rate = (ys[-1, 7] - ys[i0, 7]) / (float(rig.psi[-1]) - ys[i0, 7])
    qs = np.asarray(F.unpack(m, jnp.asarray(ys[-1]))[1])
    turn = 2 * np.arccos(min(1.0, abs(float(np.dot(qs, np.asarray(rig.orientation[-1]))))))
    return speed, rate, turn, np.linalg.norm(d_rig) / (ts[-1] - ts[i0])


def _saved_state_speed(m, sol, i0):
    """Mean of the instantaneous body speeds (`instantaneous`) at the saved states from i0."""
    return -np.mean(
        [
            float(F.instantaneous(m, t, jnp.asarray(v)).xi[0])
            for t, v in zip(sol.ts[i0:], sol.ys[i0:])
        ]
    )


#: two short runs at a small resolution (hook 6, flagellum 12, body 60) with the same save
#: times (one compiled integrator): 100x stiff from a straight hook, Table I at k_H = 1
SHORT_TS = np.linspace(0.0, 1.3e-3, 14)


@pytest.fixture(scope="module")
def short_runs():
    stiff = _stiff_swimmer(100.0, 6, 12, 60)
    soft = F.flick_swimmer(
        n_hook=6, n_flagellum=12, n_body=60, hook_stiffness=F.ConstantStiffness(T_MOTOR * 1e-7)
    )
    n = SHORT_TS.size - 1
    return dict(
        stiff=stiff,
        stiff_sol=F.simulate(stiff, SHORT_TS, tilt=0.0, chunk=n),
        soft=soft,
        soft_sol=F.simulate(soft, SHORT_TS, tilt=0.05, chunk=n),
    )


def test_short_stiff_run_swims_as_the_rigid_swimmer(short_runs):
    """Hook and flagellum 100x stiffer (EI, GJ, EA, GA) at hook 6, flagellum 12, body 60:
    over 0.3-1.3 ms (about one revolution, after the start-up transient) the coupled run's
    net displacement and motor angle match the rigid swimmer carried from the run's state
    at 0.3 ms (`rigid_trajectory`) within 0.5% (measured +0.17% and +0.04%), its final body
    orientation within 5 mrad (measured 0.6), and the rod stays within 0.5 deg of its
    reference shape. (With 6 flagellum segments the zig-zag "helix" swims at 9 um/s and
    the net displacement over a partial revolution is dominated by its wobble.)"""
    m, sol = short_runs["stiff"], short_runs["stiff_sol"]
    i0 = 3
    speed, rate, turn, u_rig = _compare_with_rigid(m, sol, i0)
    print(
        f"speed ratio {speed:.5f} (rigid {1e6 * u_rig:.2f} um/s), rate ratio {rate:.5f}, "
        f"orientation {1e3 * turn:.2f} mrad, steps {sol.num_steps}"
    )
    assert speed == pytest.approx(1.0, abs=5e-3)
    assert rate == pytest.approx(1.0, abs=5e-3)
    assert turn < 5e-3
    hook_angle, flag_angle = F.deflection(m, sol)
    assert np.max(hook_angle) < 0.5 and np.max(flag_angle) < 0.5


def test_short_run_keeps_force_and_torque_balance(short_runs):
    """Table I flagellum, k_H = 1, from a 2.9 deg tilt at hook 6, flagellum 12, body 60: at every
    saved state of 1.3 ms the total force and torque on the fluid, recomputed from the body
    point forces and rod loads, vanish (relative 1e-8), the joint delivers the motor torque,
    and the hook deflection stays below 6 deg."""
    m, sol = short_runs["soft"], short_runs["soft_sol"]
    for t, v in zip(sol.ts, sol.ys):
        assert np.all(F.balance_residual(m, t, v) < 1e-8)
    st = F.instantaneous(m, sol.ts[-1], jnp.asarray(sol.ys[-1]))
    assert float(st.loads[0, 3] - st.elastic[0, 3]) == pytest.approx(T_MOTOR, rel=1e-9)
    hook_angle, _ = F.deflection(m, sol)
    print("hook angle", np.round(hook_angle, 2), "steps", sol.num_steps)
    assert np.max(hook_angle) < 6.0


def test_third_order_stepper_follows_the_converged_trajectory(short_runs):
    """`stepper="ros34pw2"` (third-order W-method, matrices at every stage) against ROS2 at
    rtol 1e-7 (the reference) from the Table I run's state at 0.3 ms over 0.3 ms (hook 6,
    flagellum 12, body 60, saved every 23 us): at rtol 1e-4 and 1e-5 it ends within 0.05 nm
    of the reference (measured 0.009), where ROS2 ends 1.0 nm off at 1e-4 and 0.1 nm at 1e-5
    (bounds 3 and 0.5 nm), and at rtol 1e-4 it takes fewer steps than ROS2 (measured 18
    against 54)."""
    m, sol = short_runs["soft"], short_runs["soft_sol"]
    ts = np.linspace(SHORT_TS[3], 2 * SHORT_TS[3], SHORT_TS.size)
    kw = dict(state0=jnp.asarray(sol.ys[3]), chunk=ts.size - 1, max_steps=100_000)

    def run(stepper, rtol):
        out = F.simulate(m, ts, stepper=stepper, rtol=rtol, atol=rtol, **kw)
        return np.asarray(F.lab_rod(m, jnp.asarray(out.ys[-1]))[0]), out.num_steps

    ref, _ = run("reuse", 1e-7)
    dist = {}
    for stepper, rtol in (("ros34pw2", 1e-5), ("reuse", 1e-5), ("ros34pw2", 1e-4), ("reuse", 1e-4)):
        x, steps = run(stepper, rtol)
        dist[stepper, rtol] = (1e9 * np.max(np.linalg.norm(x - ref, axis=1)), steps)
    print(dist)
    assert dist["ros34pw2", 1e-5][0] < 0.05 and dist["ros34pw2", 1e-4][0] < 0.05
    assert dist["reuse", 1e-5][0] < 0.5 and dist["reuse", 1e-4][0] < 3.0
    assert dist["ros34pw2", 1e-4][1] < dist["reuse", 1e-4][1]


@pytest.mark.validation
def test_stiff_hook_and_flagellum_swim_as_the_rigid_swimmer():
    """Hook and flagellum 100x stiffer than Table I in EI and GJ (Table I EA, GA), hook 10,
    flagellum 12, body 100, 1.5 ms from a straight pre-twisted hook: over 0.5-1.5 ms the net
    displacement and motor angle match `rigid_trajectory` from the run's state at 0.5 ms
    within 0.5% (measured +0.09% and +0.03% with 0.1 ms steps).

    The mean of `instantaneous`'s body speed at the saved states does not: the W-method's
    end-of-step state sits O(h^2) off the quasi-static shape of the stiff elastic modes, and
    the velocity there is stiffness x offset, which does not vanish as the rod stiffens
    (measured -3.6% at 100x and -3.5% at 1000x EI, GJ with 0.1 ms steps). It is a property
    of evaluating the right-hand side at a saved state, not of the trajectory: 4x smaller
    steps (dt_max 25 us) shrink it more than 5x (measured -0.34%). ~4 min."""
    m = _stiff_swimmer(100.0, 10, 12, 100, stretch=False)
    ts = np.linspace(0.0, 1.5e-3, 16)
    i0 = 5
    out = {}
    for dt_max in (1e-4, 2.5e-5):
        sol = F.simulate(m, ts, tilt=0.0, dt_max=dt_max, chunk=ts.size - 1)
        speed, rate, turn, u_rig = _compare_with_rigid(m, sol, i0)
        gap = _saved_state_speed(m, sol, i0) / u_rig - 1.0
        out[dt_max] = gap
        print(
            f"dt_max {dt_max:.1e}: speed ratio {speed:.5f}, rate ratio {rate:.5f}, "
            f"orientation {1e3 * turn:.2f} mrad, saved-state speed gap {100 * gap:+.2f}%, "
            f"steps {sol.num_steps}"
        )
        assert speed == pytest.approx(1.0, abs=5e-3)
        assert rate == pytest.approx(1.0, abs=5e-3)
        hook_angle, flag_angle = F.deflection(m, sol)
        assert np.max(hook_angle) < 0.5 and np.max(flag_angle) < 0.5
    assert abs(out[2.5e-5]) < abs(out[1e-4]) / 5


@pytest.mark.validation
def test_per_node_quadrature_counts_and_rigid_swimmer():
    """Per-node quadrature: one point per hook node (5 nm apart, below their 16.5 nm blob),
    ceil(ds / eps) per flagellum node; the free rigid swimmer's speed and motor rate change
    by less than 1% against the same count on every node (benchmarks/results_flick.md)."""
    kw = dict(n_hook=20, n_flagellum=12, n_body=60, motor=Motor(T_MOTOR))
    per, uni = F.flick_swimmer(n_sub="per_node", **kw), F.flick_swimmer(n_sub="uniform", **kw)
    ds_f = float(FL.length) / 12
    nf = int(np.ceil(ds_f / (1.65 * float(FL.filament_radius))))
    assert per.n_sub == (1,) * 20 + (nf,) * 13
    assert uni.n_sub == (nf,) * 33
    a, b = F.rigid_swimmer(per), F.rigid_swimmer(uni)
    print("speed", float(a.speed / b.speed), "rate", float(a.psi_dot / b.psi_dot))
    assert float(a.speed) == pytest.approx(float(b.speed), rel=0.01)
    assert float(a.psi_dot) == pytest.approx(float(b.psi_dot), rel=0.01)
    with pytest.raises(ValueError, match="n_sub"):
        F.flick_swimmer(n_hook=2, n_flagellum=4, n_body=60, n_sub=(1, 2))


@pytest.mark.validation
def test_coloured_elastic_jacobian_equals_jacfwd():
    """The banded elastic Jacobian from 22 coloured directional derivatives equals jacfwd
    of the loads over the whole state (1e-10 of its largest entry), at a bent, twisted and
    randomly perturbed state; the right-hand side's Jacobian built on it (with the contact
    loads linearized too) reproduces the right-hand side's directional derivative (jvp)
    along random directions (1e-10), there and at a state with the rod in contact."""
    from jaxflick.flick._dynamics import (
        _derivs,
        _elastic_loads,
        _mats_of,
        _rhs,
        _x_of,
        elastic_jacobian,
    )
    from jaxflick.flick._model import contact_energy

    m = F.flick_swimmer(n_hook=4, n_flagellum=6, n_body=60, motor=Motor(T_MOTOR))
    v = F.initial_state(m, 0.4, azimuth=0.3)
    rng = np.random.default_rng(1)
    v = v + 1e-3 * jnp.asarray(rng.standard_normal(v.shape))
    t = jnp.asarray(0.0)
    ref = jax.jit(jax.jacfwd(lambda vv: _elastic_loads(m, t, vv).reshape(-1)))(v)
    got = eqx.filter_jit(elastic_jacobian)(m, t, v)
    scale = float(jnp.max(jnp.abs(ref)))
    assert float(jnp.max(jnp.abs(got - ref))) < 1e-10 * scale
    # the flagellum's tip 20 nm beside the hook's middle: contact loads active
    n = m.n_nodes - 1
    tip = jnp.array([0.5 * float(HOOK.length), 20e-9, 0.0]) / 1e-6
    touching = F.initial_state(m, 0.0).at[8 + 3 * (n - 1) : 8 + 3 * n].set(tip)
    assert float(contact_energy(m, _x_of(m, touching))) > 0
    derivs = eqx.filter_jit(lambda vv, mt: _derivs(m, t, vv, mt, "coloured"))
    jvp = jax.jit(lambda vv, mt, d: jax.jvp(lambda w: _rhs(m, t, w, mt), (vv,), (d,))[1])
    for state in (v, touching):
        mats = _mats_of(m, state)
        _, _, jc = derivs(state, mats)
        for _ in range(2):
            d = jnp.asarray(rng.standard_normal(v.shape))
            want = jvp(state, mats, d)
            err = float(jnp.max(jnp.abs(jc @ d - want)))
            assert err < 1e-10 * float(jnp.max(jnp.abs(want)))
