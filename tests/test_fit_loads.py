"""Per-run physics (`jaxflick.fit`, also reachable as `jaxflick.runs.*`): 1D and Stokeslet
hook loads, k_H* per geometry, classification, and the Figs 1/5 builders."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxflick import Fluid, fit, hook, rft, runs, stokes
from jaxflick.fit._loads import KH_CHUNK
from jaxflick.params import EI_UNWOUND, EI_WOUND
from jaxflick.plots import fig1_runs, fig5_runs


@pytest.fixture
def table():
    return runs.synthetic_runs(seed=11, n_pre=3, n_post=2)


def test_rft_loads_vmapped_equal_per_run_calls_and_are_linear_in_speed(table):
    loads = fit.hook_loads(table, model="rft")
    flags = table.flagella()
    for i in range(table.n):
        pick = lambda t: jax.tree_util.tree_map(lambda x: x[i], t)
        ref = rft.loads_at_speed(pick(table.bodies()), pick(flags), Fluid(), table.speed[i])
        assert float(loads.F_x[i]) == pytest.approx(float(ref.F_x), rel=1e-13)
        assert float(loads.M_x[i]) == pytest.approx(float(ref.M_x), rel=1e-13)
    fast = runs.Runs(
        run_id=table.run_id,
        pre_flick=table.pre_flick,
        body_length=table.body_length,
        body_width=table.body_width,
        speed=2 * table.speed,
    )
    doubled = fit.hook_loads(fast, model="rft")
    np.testing.assert_allclose(doubled.M_x, 2 * np.asarray(loads.M_x), rtol=1e-13)
    assert runs.hook_loads is fit.hook_loads and runs.critical_kh is fit.run_kh_star


def test_bad_model_is_a_value_error(table):
    with pytest.raises(ValueError, match="model = 'bem' is invalid"):
        fit.hook_loads(table, model="bem")
    with pytest.raises(ValueError, match="body_method = 'cube' is invalid"):
        fit.run_kh_star(table, body_method="cube")


def test_classify_matches_hand_computation(table):
    torque = np.array([2500e-21, 800e-21, 1500e-21, 2000e-21, 1000e-21])
    force = np.array([1.5e-12, 0.5e-12, 1.0e-12, 1.2e-12, 0.6e-12])
    ks = np.array([0.55, 0.5, 0.6, 0.55, 0.5])
    c = fit.classify(table, torque, force, ks, ei_pre=EI_UNWOUND, ei_post=EI_WOUND)
    pre = np.asarray(table.pre_flick)
    ei = np.where(pre, EI_UNWOUND, EI_WOUND)
    inv_kh = torque * 100e-9 / ei
    np.testing.assert_allclose(c.inv_kh, inv_kh, rtol=1e-14)
    assert c.dynamic_unstable.tolist() == (inv_kh > 1 / ks).tolist()
    f_cr, m_cr = math.pi**2 * ei / 1e-14, 2 * math.pi * ei / 1e-7
    np.testing.assert_allclose(c.f_over_fcr, force / f_cr, rtol=1e-12)
    np.testing.assert_allclose(c.m_over_mcr, torque / m_cr, rtol=1e-12)
    eu = force / f_cr + (torque / m_cr) ** 2
    np.testing.assert_allclose(c.euler_value, eu, rtol=1e-12)
    assert c.euler_unstable.tolist() == (eu >= 1).tolist()
    assert int(np.sum(c.euler_unstable & pre)) == 1  # run 0: 2500 > 2262 pN nm


def _classes(table, loads, scale=1.0):
    return fit.classify(
        table,
        scale * loads.M_x,
        loads.F_x,
        np.full(table.n, 0.55),
        ei_pre=EI_UNWOUND,
        ei_post=EI_WOUND,
    )


def test_figures_build_and_say_synthetic(table):
    loads = fit.hook_loads(table, model="rft")
    f1 = fig1_runs(table, _classes(table, loads, 2.4), _classes(table, loads), dashed_ratio=0.3)
    texts = [t.get_text() for t in f1.axes[0].texts] + [f1.axes[0].get_title()]
    assert any("SYNTHETIC" in t for t in texts)
    assert any("synthetic example" in t and "Table S1" in t for t in texts)
    assert len(f1.axes[0].lines) == 2  # Euler line and the dashed one
    f5 = fig5_runs(table, np.linspace(1, 3, 5), np.full(5, 1.8), euler_inv_kh=6.1)
    assert any("SYNTHETIC" in t.get_text() for t in f5.axes[0].texts)
    # a real (non-synthetic) table gets no watermark
    real = runs.Runs(
        run_id=table.run_id,
        pre_flick=table.pre_flick,
        body_length=table.body_length,
        body_width=table.body_width,
        speed=table.speed,
    )
    f = fig1_runs(real, None, _classes(real, loads))
    assert not any("SYNTHETIC" in t.get_text() for t in f.axes[0].texts)
    assert "synthetic" not in f.axes[0].get_title()


def test_dashed_euler_line_is_the_criterion_for_ei_1e26():
    table = runs.synthetic_runs(n_pre=1, n_post=1)
    loads = fit.HookLoads(np.array([1e-12, 1e-12]), np.array([1e-18, 1e-18]))
    f = fig1_runs(table, None, _classes(table, loads), dashed_ratio=1e-26 / EI_UNWOUND)
    x, y = f.axes[0].lines[1].get_data()
    # back to physical loads with the EI_u normalisation, then the criterion with EI = 1e-26
    m = x * 2 * math.pi * EI_UNWOUND / 100e-9
    fo = y * math.pi**2 * EI_UNWOUND / 1e-14
    ok = fo >= 0
    np.testing.assert_allclose(hook.euler_criterion(fo[ok], m[ok], 1e-26, 100e-9), 1.0, rtol=1e-12)


@pytest.mark.slow
def test_stokeslet_loads_match_the_swimmer_and_are_cached(tmp_path, monkeypatch):
    monkeypatch.setenv("JAXFLICK_CACHE", str(tmp_path))
    from jaxflick.params import CellBody, Flagellum

    table = runs.synthetic_runs(seed=11, n_pre=1, n_post=1).take([0])
    kw = {"n_body": 150}
    loads = fit.hook_loads(table, model="stokes", stokes_kwargs=kw)
    body = CellBody(length=table.body_length[0], width=table.body_width[0])
    ref = stokes.loads_at_speed(body, Flagellum(), Fluid(), table.speed[0], **kw)
    assert float(loads.F_x[0]) == pytest.approx(float(ref.F_x), rel=1e-10)
    assert float(loads.M_x[0]) == pytest.approx(float(ref.M_x), rel=1e-10)
    r = fit.hook_loads(table, model="rft")
    print(
        f"Stokeslet / 1D: F_x {float(loads.F_x[0] / r.F_x[0]):.3f} (paper ~1.3), "
        f"M_x {float(loads.M_x[0] / r.M_x[0]):.3f} (paper ~2.4)"
    )
    monkeypatch.setattr(stokes, "loads_at_speed", lambda *a, **k: 1 / 0)  # must not be called
    again = fit.hook_loads(table, model="stokes", stokes_kwargs=kw)
    np.testing.assert_array_equal(np.asarray(again.M_x), np.asarray(loads.M_x))


@pytest.mark.parametrize("n", [1, KH_CHUNK, KH_CHUNK + 3])
def test_kh_star_chunks_keep_every_body_in_its_place(n, monkeypatch):
    """`run_kh_star` cuts the bodies into chunks of `KH_CHUNK` (the last padded): with a
    per-body stand-in for `critical_kh_batch`, every body gets its own value, the padding is
    dropped and every call sees exactly `KH_CHUNK` bodies."""
    from jaxflick import stability
    from jaxflick.fit._loads import _chunked_kh_star

    sizes = []

    def fake(template, rb, **kw):
        sizes.append(rb.shape[0])
        return rb[:, 0, 0] * kw["scale"]

    monkeypatch.setattr(stability, "critical_kh_batch", fake)
    rb = jnp.arange(n, dtype=float)[:, None, None] * jnp.ones((n, 6, 6)) + 1.0
    out = _chunked_kh_star(None, rb, {"scale": 2.0})
    np.testing.assert_array_equal(out, 2.0 * (np.arange(n) + 1.0))
    assert sizes == [KH_CHUNK] * (-(-n // KH_CHUNK))


@pytest.mark.slow
def test_kh_star_batch_matches_single_geometry_calls(tmp_path, monkeypatch):
    """Ten runs: two chunks of `KH_CHUNK` = 8 bodies, the second padded; every k_H* equals the
    single-geometry `stability.critical_kh`."""
    from jaxflick import stability
    from jaxflick.params import CellBody, Flagellum
    from jaxflick.swim import Swimmer

    monkeypatch.setenv("JAXFLICK_CACHE", str(tmp_path))
    table = runs.synthetic_runs(seed=11, n_pre=5, n_post=5)
    assert table.n > KH_CHUNK
    kw = {"n_scan": 4, "n_steps": 16}
    ks = fit.run_kh_star(table, **kw)
    for i in range(table.n):
        body = CellBody(length=table.body_length[i], width=table.body_width[i])
        sw = Swimmer.from_params(body, Flagellum(), Fluid(), body_method="spheroid")
        one = stability.critical_kh(sw, **kw)
        print(
            f"k_H* run {table.run_id[i]}: batch {float(ks[i]):.5f}, single "
            f"{float(one.k_h):.5f} (paper, mean geometry: 0.552)"
        )
        assert float(ks[i]) == pytest.approx(float(one.k_h), rel=1e-8)
