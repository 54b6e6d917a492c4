"""Tests of jaxflick.stability: return map, Floquet multipliers, line map, k_H*.

Fast tests use the stand-in matrices of tests/_standins.py (Oberbeck spheroid at the pole,
RFT helix) and the tangent linear hook (exact m -> 0 derivative of the hook map), so they do
not depend on the Stokeslet resolution; numbers are compared with the paper in the printout.

Also: the CLI sub-command and the reproduce stage, and the headline k_H* of the Table I swimmer
against references computed here (default vs a finer mesh within 1.5%; quick mode's coarse mesh
vs the default within 3%), never against the paper's number."""

from __future__ import annotations

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _standins import helix_rft_resistance, spheroid_pole_resistance
from helpers import central_difference, convergence_order, fd_jvp, host_callbacks

import jaxflick as jf
from jaxflick import cli, swim
from jaxflick import stability as st
from jaxflick.reproduce.stability import QUICK_RESOLUTION
from jaxflick.stability._critical import _critical_core_jit, _kstar_diff, _kstar_or_nan, _scan_grid
from jaxflick.stability._map import _floquet_jit, _revolution

PAPER_KH_STAR = 0.552


@pytest.fixture(scope="module")
def sw():
    Rc = spheroid_pole_resistance()
    Rf, tip, _ = helix_rft_resistance()
    return swim.Swimmer(Rc, Rf, tip, hook_model=swim.LinearHook("tangent"))


@pytest.fixture(scope="module")
def flo(sw):
    return {k: st.floquet(sw, k) for k in (1.0, 0.36)}


@pytest.fixture(scope="module")
def crit(sw):
    return st.critical_kh(sw)


@pytest.mark.validation
def test_return_map_converges_at_fifth_order(sw):
    c = jnp.array([1e-3, 2e-3])
    ref = st.return_map(sw, 0.7, c, n_steps=128)[0]
    ns = np.array([8, 12, 16])
    errs = [float(jnp.max(jnp.abs(st.return_map(sw, 0.7, c, n_steps=int(n))[0] - ref))) for n in ns]
    order = -convergence_order(1.0 / ns, errs)
    print(f"\nreturn map: errors {errs}, observed order {-order:.2f} in 1/n (Tsit5: 5)")
    assert -order > 4.0
    assert errs[-1] < 1e-9


@pytest.mark.validation
def test_fixed_point_and_jacobian(sw, flo):
    for k, fr in flo.items():
        cn, T = st.return_map(sw, k, fr.c)
        np.testing.assert_allclose(cn, fr.c, atol=1e-11)
        # jacfwd through diffrax vs central finite differences of the map
        for v in (jnp.array([1.0, 0.0]), jnp.array([0.0, 1.0])):
            fd = fd_jvp(lambda x: st.return_map(sw, k, x)[0], fr.c, v, rel_step=1e-6)
            np.testing.assert_allclose(fr.jacobian @ v, fd, rtol=0, atol=1e-7)
        assert int(fr.newton_steps) <= 10
        np.testing.assert_allclose(T, fr.period, rtol=1e-10)


@pytest.mark.validation
def test_orbit_stable_above_unstable_below(flo):
    f1, f36 = flo[1.0], flo[0.36]
    print(
        f"\nk_H = 1: multipliers {np.asarray(f1.multipliers)}, "
        f"|.| = {float(f1.spectral_radius):.5f}"
        f"\nk_H = 0.36: multipliers {np.asarray(f36.multipliers)}, |.| = "
        f"{float(f36.spectral_radius):.5f}"
        f"\norbit centre theta* = {np.degrees(float(f1.theta_star)):.2e} deg (k_H=1), "
        f"{np.degrees(float(f36.theta_star)):.2e} deg (k_H=0.36); paper: < 0.01 deg"
        f"\norbit theta range at k_H=1: {np.degrees(np.asarray(f1.theta_range))} deg"
    )
    assert float(f1.spectral_radius) < 1 < float(f36.spectral_radius)
    for fr in (f1, f36):  # a complex pair (precession rotates the perturbation)
        assert abs(float(jnp.imag(fr.multipliers[0]))) > 1e-3
        np.testing.assert_allclose(jnp.abs(fr.multipliers), fr.spectral_radius, rtol=1e-12)
        assert np.degrees(float(fr.theta_star)) < 0.01


def _perturbed_run(sw, fr, k, amp, n_rev):
    """Time evolution from the orbit's section point pushed by amp along the line normal."""
    Rc, Rf, _ = sw._scaled()
    hk = sw.hook_model.prepare(jnp.asarray(k))
    # chart tangent of the orbit at the section: d c / d gamma by a tiny step of the map field
    sol = _revolution(
        sw, Rc, Rf, hk, fr.c, 32, saveat=__import__("diffrax").SaveAt(ts=jnp.array([0.0, 1e-4]))
    )
    c1 = swim.quaternion_to_matrix(sol.ys["q"][1])[1:, 0]
    tangent = np.asarray(c1 - fr.c)
    t = tangent / np.linalg.norm(tangent)
    normal = np.array([-t[1], t[0]])
    q0 = st.section_orientation(fr.c + amp * jnp.asarray(normal))
    tr = swim.simulate(sw, k, n_rev, q0=q0, samples_per_revolution=64, rtol=1e-11, atol=1e-12)
    return tr, tangent


@pytest.mark.parametrize("k", [1.0, 0.36])
@pytest.mark.validation
def test_line_map_and_direct_evolution_agree_with_multipliers(sw, flo, k):
    """Cross-checks of the multiplier criterion (paper §III.A): (a) the 1-D line Poincare map
    (characteristic recurrence of its crossings) and (b) direct time evolution sampled once
    per revolution, which must also reproduce the iterates of the return map."""
    fr = flo[k]
    n_rev = 40.0 if k == 1.0 else 25.0
    tr, tangent = _perturbed_run(sw, fr, k, 1e-6, n_rev)
    lm = st.line_map(tr, fr.c, tangent, window=2e-3)
    mu = np.sort_complex(lm.mu)
    lam = np.sort_complex(np.asarray(fr.multipliers))
    print(
        f"\nk_H = {k}: line map mu = {mu}, |g~| = {lm.g_tilde:.5f}; Floquet {lam}, "
        f"|lambda| = {float(fr.spectral_radius):.5f} ({lm.zeta.size} crossings)"
    )
    np.testing.assert_allclose(mu, lam, atol=2e-3)
    assert (lm.g_tilde < 1) == (float(fr.spectral_radius) < 1)
    # (b) section points of the time integration = return-map iterates
    pts = st.section_points(tr)
    x = np.asarray(tr.r[0, 1:])
    for n in range(min(10, len(pts))):
        x = np.asarray(st.return_map(sw, k, jnp.asarray(x))[0])
        np.testing.assert_allclose(pts[n], x, atol=1e-9)
    dev = np.linalg.norm(pts - np.asarray(fr.c)[None, :], axis=1)
    rate = np.exp(np.polyfit(np.arange(dev.size), np.log(dev), 1)[0])
    print(f"direct evolution: |c_n - c*| changes by {rate:.5f} per revolution")
    np.testing.assert_allclose(rate, float(fr.spectral_radius), atol=2e-3)


def test_critical_kh(sw, crit):
    k = float(crit.k_h)
    rho = float(st.floquet(sw, k).spectral_radius)
    below = np.abs(np.asarray(crit.multipliers_below))
    above = np.abs(np.asarray(crit.multipliers_above))
    print(
        f"\nk_H* = {k:.6f} (stand-in RFT/spheroid matrices, tangent hook; paper {PAPER_KH_STAR})"
        f" in {int(crit.newton_steps)} Newton steps from bracket {np.asarray(crit.bracket)}"
        f"\nmultipliers at k*: {np.asarray(crit.multipliers)}; |.| below {below}, above {above}"
        f"; complex pair (Neimark-Sacker): {bool(crit.complex_pair)}"
    )
    assert abs(rho - 1) < 1e-8
    np.testing.assert_allclose(np.abs(np.asarray(crit.multipliers)), 1.0, atol=1e-8)
    assert np.all(below > 1) and np.all(above < 1)
    assert bool(crit.complex_pair)
    assert int(crit.newton_steps) <= 8
    assert float(crit.bracket[0]) < k < float(crit.bracket[1])


@pytest.mark.validation
def test_critical_kh_implicit_derivative_vs_fd(sw, crit):
    """d k*/d s for R_c -> s R_c by implicit differentiation (jvp through both root finds)
    against central finite differences of critical_kh."""

    def kstar(s):
        m = eqx_replace(sw, s)
        return st.critical_kh(m).k_h

    grid = _scan_grid((0.25, 2.0), 10)
    dk = jax.jit(jax.jacfwd(lambda s: _kstar_diff(eqx_replace(sw, s), grid)))(1.0)
    fd = central_difference(lambda s: float(kstar(s)), 1.0, rel_step=1e-4)
    print(f"\nd k*/d ln R_c: implicit {float(dk):.6f}, finite difference {float(fd):.6f}")
    np.testing.assert_allclose(dk, fd, rtol=1e-4)


def eqx_replace(sw, s):
    import equinox as eqx

    return eqx.tree_at(lambda m: m.body_resistance, sw, sw.body_resistance * s)


@pytest.mark.slow
def test_critical_kh_batch_one_compile(sw, crit):
    R = jnp.stack([sw.body_resistance, sw.body_resistance * 1.2])
    ks = st.critical_kh_batch(sw, R)
    np.testing.assert_allclose(ks[0], crit.k_h, rtol=1e-9)
    np.testing.assert_allclose(ks[1], st.critical_kh(eqx_replace(sw, 1.2)).k_h, rtol=1e-9)
    with pytest.raises(ValueError, match="body_resistances"):
        st.critical_kh_batch(sw, R[0])


@pytest.mark.validation
def test_failures_return_codes_or_raise_with_the_reason(sw):
    """A non-finite k_h (no fixed point), a k_range with no crossing: a code, or a raise."""
    fl = st.floquet(sw, float("nan"), throw=False)
    assert int(fl.result) == 1
    with pytest.raises(RuntimeError, match="floquet at k_h = nan: Newton on the return map"):
        st.floquet(sw, float("nan"))
    cr = st.critical_kh(sw, k_range=(1.0, 2.0), throw=False)  # default grid size: no recompile
    assert int(cr.result) == 1 and np.isnan(float(cr.k_h))
    with pytest.raises(RuntimeError, match="no crossing"):
        st.critical_kh(sw, k_range=(1.0, 2.0))


@pytest.mark.validation
def test_compiled_programs_have_no_host_callbacks(sw):
    """The Floquet and k_H* programs report failures as codes (checked in Python), so they
    hold no host callback and JAX's persistent cache can store them."""
    assert host_callbacks(lambda k: _floquet_jit(sw, k, 32, 1e-11, 1e-12, 40), 1.0) == 0
    grid = _scan_grid((0.25, 2.0), 10)
    assert host_callbacks(lambda g: _critical_core_jit(sw, g, 32, 1e-10, 1e-10, 30), grid) == 0
    # the check can fail: a solver that raises inside the program has one
    assert (
        host_callbacks(
            lambda x: jf._validate.raise_on_result(x, x.astype(int), ("ok", "bad"), "t"), 1.0
        )
        > 0
    )


def test_bad_input(sw):
    with pytest.raises(ValueError, match="n_steps"):
        st.return_map(sw, 1.0, jnp.zeros(2), n_steps=2)
    with pytest.raises(ValueError, match="k_range"):
        st.critical_kh(sw, k_range=(1.0, 0.5))
    with pytest.raises(ValueError, match="n_scan"):
        st.critical_kh(sw, n_scan=1)


@pytest.mark.slow
def test_geometry_sensitivities_vs_fd():
    """d ln k*/d ln p through the closed-form/RFT resistance assembly vs finite differences."""
    build, table1 = st.geometry_builder(swim.LinearHook("tangent"))
    names = ("body_length", "pitch")
    k0, sens = st.kh_sensitivities(build, {n: table1[n] for n in names})
    grid = _scan_grid((0.25, 2.0), 10)
    kfun = jax.jit(lambda p: _kstar_or_nan(build(p), grid, 32, 1e-12, 1e-12, 30))
    print(f"\nk* = {k0:.6f} (closed-form body + RFT flagellum, tangent hook)")
    for n in names:
        fd = central_difference(
            lambda lp: float(jnp.log(kfun({n: jnp.exp(lp)}))), np.log(table1[n]), rel_step=1e-4
        )
        print(f"d ln k*/d ln {n}: autodiff {sens[n]:.6f}, finite difference {fd:.6f}")
        np.testing.assert_allclose(sens[n], fd, rtol=1e-3, atol=1e-5)


@pytest.mark.validation
def test_kh_star_vs_flagellum_discretization_and_regularization():
    """How k_H* moves with the Stokeslet flagellum's points per ring and eps (our hook).

    Prints the table; asserts that the finest two resolutions agree within 2% and that the
    observed change with eps is smooth (monotone) -- values, not the paper's, are reported.
    """
    import jaxflick as jf
    from jaxflick import stokes

    body, flag, fluid = jf.CellBody(), jf.Flagellum(), jf.Fluid()
    Rc = stokes.body_resistance(body, fluid, gap=0.0)
    tip = jnp.zeros(3)
    rows = []
    # mesh.helix_tube needs n_per_ring >= 7 (point spacing <= filament radius)
    for npr, er in ((7, 0.35), (8, 0.35), (7, 0.25), (7, 0.5)):
        Rf = stokes.flagellum_resistance(flag, fluid, n_per_ring=npr, eps_ratio=er)
        sw = swim.Swimmer(Rc, Rf, tip, hook_model=swim.LinearHook("ours"))
        rows.append((npr, er, float(st.critical_kh(sw).k_h)))
        print(f"n_per_ring = {npr}, eps_ratio = {er}: k_H* = {rows[-1][2]:.5f}")
    k_npr = [r[2] for r in rows[:2]]
    assert abs(k_npr[-1] - k_npr[-2]) < 0.02 * k_npr[-1]
    k_eps = [rows[2][2], rows[0][2], rows[3][2]]
    assert (np.diff(k_eps) > 0).all() or (np.diff(k_eps) < 0).all()


def test_cli_help_lists_stability(capsys):
    with pytest.raises(SystemExit):
        cli.main(["stability", "--help"])
    out = capsys.readouterr().out
    assert "k_H*" in out and "--resistance" in out and "--hook" in out


def test_cli_rejects_bad_body(capsys):
    rc = cli.main(["stability", "--body-length", "1.0", "--body-width", "2.0"])
    assert rc == 2
    assert "--body-width" in capsys.readouterr().err


@pytest.mark.slow
def test_cli_stability_closed_form(capsys):
    rc = cli.main(["stability", "--resistance", "closed-form", "--hook", "tangent"])
    assert rc == 0
    out = capsys.readouterr().out
    print(out)
    k = float(next(ln for ln in out.splitlines() if ln.startswith("k_H* =")).split()[2])
    assert 0.25 < k < 2.0
    assert "body_length" in out and "filament_radius" in out


@pytest.mark.slow
def test_stage_quick(tmp_path):
    from jaxflick.reproduce import stability

    res = stability.run(tmp_path, True)
    assert (tmp_path / "fig3.png").exists()
    json.dumps(res)
    ks = res["kh_star"]
    print(f"\nquick stage: k_H* = {ks['ours']:.4f} vs paper {ks['paper']} ({ks['note']})")
    assert 0.25 < ks["ours"] < 2.0
    assert res["neimark_sacker_complex_pair"] is True
    assert res["theta_star_deg"]["ours"] < 0.01
    assert np.isfinite(res["max_precession_deflection_deg"]["ours"])


def _kh_star(**resolution) -> float:
    sw = swim.Swimmer.from_params(jf.CellBody(), jf.Flagellum(), jf.Fluid(), **resolution)
    return float(st.critical_kh(sw).k_h)


@pytest.fixture(scope="module")
def k_default():
    return _kh_star()


@pytest.mark.validation
def test_kh_star_converged_in_the_mesh(k_default):
    k_fine = _kh_star(body_kwargs={"n": 1600}, flagellum_kwargs={"n_per_ring": 9})
    print(f"k_H*: default {k_default:.5f}, finer mesh {k_fine:.5f}")
    assert abs(k_default - k_fine) < 0.015 * k_fine


@pytest.mark.validation
def test_quick_mode_kh_star_is_the_default_model_coarser(k_default):
    k_quick = _kh_star(**QUICK_RESOLUTION)
    print(f"k_H*: default {k_default:.5f}, quick {k_quick:.5f}")
    assert abs(k_quick - k_default) < 0.03 * k_default


@pytest.mark.validation
def test_coupled_models_rigid_swimmer_converges_to_the_surface_kh_star(k_default):
    """k_H* of `flick.rigid_flagellum_swimmer` (the coupled model's body points and flagellum
    centreline blobs, another discretization of the same rigid swimmer) against the surface
    Stokeslets' default: within 1.5% at the coupled model's default resolution (hook 20,
    flagellum 30, body 200) and 1% at its fine one (40/40/400); its small test resolution
    (flagellum 6 segments: not a helix, about 1.5 segments per turn) is > 30% low, which is
    why the coupled onset there is compared with this k_H* at the same resolution."""
    from jaxflick import flick as F

    ks = {}
    for name in ("small", "default", "fine"):
        nh, nf, nb = F.RESOLUTIONS[name]
        m = F.flick_swimmer(n_hook=nh, n_flagellum=nf, n_body=nb)
        ks[name] = float(st.critical_kh(F.rigid_flagellum_swimmer(m)).k_h)
    print(f"k_H*: surface {k_default:.4f}, coupled model's discretization {ks}")
    assert abs(ks["default"] / k_default - 1) < 0.015
    assert abs(ks["fine"] / k_default - 1) < 0.01
    assert ks["small"] < 0.7 * k_default
