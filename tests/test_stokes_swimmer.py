"""The free swimmer (§I.A): pusher sign, force/torque balance, Table I loads vs the 1D model."""

import numpy as np
import pytest

from jaxflick import CellBody, Flagellum, Fluid, rft, stokes

SMALL = dict(n_body=200)
SMALL_BODY = CellBody(length=1.6e-6, width=0.6e-6)
SMALL_FLAG = Flagellum(length=1.5e-6)


def test_pusher_and_linearity():
    out1 = stokes.free_swimmer(SMALL_BODY, SMALL_FLAG, Fluid(), 1.0, cache=False, **SMALL)
    out3 = stokes.free_swimmer(SMALL_BODY, SMALL_FLAG, Fluid(), 3.0, cache=False, **SMALL)
    assert float(out1.velocity[0]) < 0  # swims toward -x: the body leads, flagellum pushes
    assert float(out1.F_x) > 0  # hook compressed
    assert float(out1.M_x) > 0 and float(out1.M_M) < 0  # M_M < 0 drives +x spin
    assert float(out1.angular_velocity[0]) < 0  # body counter-rotates
    for k in ("velocity", "angular_velocity", "hook_force", "hook_torque"):
        np.testing.assert_allclose(getattr(out3, k), 3 * getattr(out1, k), rtol=1e-12)


def test_force_and_torque_free_against_eq7_without_interaction():
    """Eq 7 (no body-flagellum interaction) from the separate matrices is close to the full one.

    The 12 x 12 system of Eq 7 for M_app = 0 and a prescribed relative spin is solved with the
    separately computed R_c and R_f; hydrodynamic interaction changes the result, but only by
    tens of percent at this separation.
    """
    fl = Fluid()
    rc = np.asarray(stokes.body_resistance(SMALL_BODY, fl, n=200, cache=False))
    rf = np.asarray(stokes.flagellum_resistance(SMALL_FLAG, fl, cache=False))
    # unknowns V (3), Omega_c (3); flagellum Omega_f = Omega_c + e_x; (R_c + R_f) [V; Oc] = -R_f e
    e = np.array([0, 0, 0, 1.0, 0, 0])
    v = -np.linalg.solve(rc + rf, rf @ e)
    full = stokes.free_swimmer(SMALL_BODY, SMALL_FLAG, fl, 1.0, cache=False, **SMALL)
    ratio_u = float(full.velocity[0]) / v[0]
    ft_noint = rf @ (v + e)
    ratio_m = float(full.M_x) / ft_noint[3]
    print(f"full / no-interaction: U_x {ratio_u:.3f}, M_x {ratio_m:.3f}")
    assert 0.7 < ratio_u < 1.3 and 0.7 < ratio_m < 1.3
    np.testing.assert_allclose(full.R_total, full.R_total.T, rtol=1e-12)
    assert stokes.is_spd(full.R_total)


def test_phase_dependence_small():
    out = stokes.loads_at_speed(
        SMALL_BODY, SMALL_FLAG, Fluid(), 50e-6, phases=(0.0, np.pi / 2, np.pi), cache=False, **SMALL
    )
    spread = np.asarray(out.phase_spread)
    print(f"phase spread (max-min)/mean of speed, F_x, M_x per unit omega: {spread}")
    assert np.all(spread < 0.01)


def test_overlap_and_bad_input():
    with pytest.raises(ValueError, match="overlapping"):
        stokes.free_swimmer(SMALL_BODY, SMALL_FLAG, Fluid(), gap=0.0, cache=False, **SMALL)
    with pytest.raises(ValueError, match="gap"):
        stokes.free_swimmer(SMALL_BODY, SMALL_FLAG, Fluid(), gap=-1e-7, cache=False, **SMALL)
    with pytest.raises(ValueError, match="speed"):
        stokes.loads_at_speed(SMALL_BODY, SMALL_FLAG, Fluid(), -1.0)
    with pytest.raises(ValueError, match="coefficients"):
        rft.loads_at_speed(SMALL_BODY, SMALL_FLAG, Fluid(), 1e-5, "resistive")
    # one eps ratio per surface: a single `eps_ratio` is not silently ignored
    with pytest.raises(TypeError, match="eps_ratio.*body_eps_ratio"):
        stokes.loads_at_speed(SMALL_BODY, SMALL_FLAG, Fluid(), 1e-5, eps_ratio=0.35)


def test_eps_ratio_per_surface():
    """`body_eps_ratio` sets the body's blobs and `flagellum_eps_ratio` the tube's: the
    swimmer equals the solve on points built with each ratio on its own surface; the
    defaults are 0.35 (body) and 0.44 (flagellum) x the local point spacing."""
    from jaxflick import mesh
    from jaxflick.stokes._swimmer import _swimmer_unit

    fluid, n_rings = Fluid(), 96
    got = stokes.free_swimmer(
        SMALL_BODY,
        SMALL_FLAG,
        fluid,
        n_rings=n_rings,
        body_eps_ratio=0.5,
        flagellum_eps_ratio=0.3,
        cache=False,
        **SMALL,
    )
    bp, be = stokes.body_points(SMALL_BODY, n=200, eps_ratio=0.5)
    fp, fe = stokes.flagellum_points(SMALL_FLAG, n_rings=n_rings, eps_ratio=0.3)
    ref = _swimmer_unit(bp, be, fp, fe, fluid.viscosity, "dense")
    np.testing.assert_allclose(got.velocity, ref["velocity"], rtol=1e-12)
    np.testing.assert_allclose(got.hook_torque, ref["hook_torque"], rtol=1e-12)
    _, _, hb = mesh.ellipsoid(SMALL_BODY.a, SMALL_BODY.b, 200)
    assert float(stokes.body_points(SMALL_BODY, n=200)[1][0]) == pytest.approx(0.35 * hb)
    _, _, hf = mesh.helix_tube(SMALL_FLAG, n_rings, stokes.DEFAULT_N_PER_RING)
    assert float(stokes.flagellum_points(SMALL_FLAG, n_rings=n_rings)[1][0]) == pytest.approx(
        0.44 * hf
    )


def mean_swimmer_report(speed=70e-6, **kw):
    body, flag, fluid = CellBody(), Flagellum(), Fluid()
    ours = stokes.loads_at_speed(body, flag, fluid, speed, **kw)
    gh = rft.loads_at_speed(body, flag, fluid, speed, "gray-hancock")
    li = rft.loads_at_speed(body, flag, fluid, speed, "lighthill")
    rep = {
        "F_x_pN": float(ours.F_x) * 1e12,
        "M_x_pNnm": float(ours.M_x) * 1e21,
        "M_over_F_um": float(ours.M_x / ours.F_x) * 1e6,
        "um_per_motor_turn": float(ours.distance_per_motor_turn) * 1e6,
        "um_per_flagellar_turn": float(ours.distance_per_flagellar_turn) * 1e6,
        "F_ratio_gh": float(ours.F_x / gh.F_x),
        "M_ratio_gh": float(ours.M_x / gh.M_x),
        "F_ratio_lighthill": float(ours.F_x / li.F_x),
        "M_ratio_lighthill": float(ours.M_x / li.M_x),
        "rft_um_per_turn_gh": float(speed / (gh.omega / (2 * np.pi))) * 1e6,
    }
    return rep


@pytest.mark.validation
def test_table1_mean_swimmer():
    """Table I swimmer at default resolution, 70 um/s: our loads and their 1D-model ratios.

    Asserts OUR values (computed at default resolution, this code) within 3%, and prints the
    paper's (F ratio ~1.3, M ratio ~2.4; 0.113 um per turn measured by Magariyama 1995).
    """
    rep = mean_swimmer_report(cache=False)
    print("Table I mean swimmer at 70 um/s:", {k: round(v, 4) for k, v in rep.items()})
    print(
        f"  F_x/F_1D = {rep['F_ratio_gh']:.2f} (paper ~1.3), M_x/M_1D = {rep['M_ratio_gh']:.2f}"
        f" (paper ~2.4), distance per flagellar turn {rep['um_per_flagellar_turn']:.3f} um "
        f"(measured 0.113 um)"
    )
    # paper's load ranges: F 0.4-1.7 pN and M 700-2860 pN nm over speeds ~25-110 um/s
    assert 0.4 < rep["F_x_pN"] < 2.5 and 700 < rep["M_x_pNnm"] < 4000
    expected = {"F_x_pN": 1.71, "M_x_pNnm": 2476.0, "um_per_flagellar_turn": 0.0500}
    for k, v in expected.items():
        assert abs(rep[k] / v - 1) < 0.03, (k, rep[k], v)
    assert 1.0 < rep["F_ratio_gh"] < 2.0 and 1.5 < rep["M_ratio_gh"] < 3.5


@pytest.mark.validation
def test_loads_gradient_vs_finite_difference():
    """d(F_x, M_x) / d(body length, helix radius) of the free swimmer at fixed speed vs FD."""
    import jax
    import jax.numpy as jnp
    from helpers import central_difference

    def loads(length, radius):
        body = CellBody(length=length, width=0.6e-6)
        flag = Flagellum(length=0.8e-6, helix_radius=radius)
        out = stokes.loads_at_speed(body, flag, Fluid(), 50e-6, n_body=80, n_rings=52, cache=False)
        return jnp.stack([out.F_x, out.M_x])

    l0, r0 = 1.6e-6, 0.14e-6
    gl, gr = jax.jacfwd(loads, argnums=(0, 1))(jnp.asarray(l0), jnp.asarray(r0))
    fl = central_difference(lambda x: np.asarray(loads(x, r0)), l0)
    fr = central_difference(lambda x: np.asarray(loads(l0, x)), r0)
    print(f"d(F_x, M_x)/d(2a) AD {np.asarray(gl)} FD {fl}; d/dR AD {np.asarray(gr)} FD {fr}")
    np.testing.assert_allclose(gl, fl, rtol=1e-4)
    np.testing.assert_allclose(gr, fr, rtol=1e-4)


@pytest.mark.validation
def test_table1_swimmer_resolution():
    """Loads at 70 um/s change < 1% from the default resolution to finer body / tube meshes."""
    base = mean_swimmer_report(cache=False)
    for kw in ({"n_body": 1600}, {"n_per_ring": 8}):
        fine = mean_swimmer_report(cache=False, **kw)
        rel = {k: fine[k] / base[k] - 1 for k in ("F_x_pN", "M_x_pNnm", "um_per_flagellar_turn")}
        print(kw, {k: round(v, 4) for k, v in rel.items()})
        assert all(abs(v) < 0.01 for v in rel.values())
