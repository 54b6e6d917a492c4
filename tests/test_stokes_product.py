"""Products of the hydrodynamics issue: Fig 1 panel, `jaxflick loads`, the reproduce stage."""

import json

import numpy as np
import pytest
from matplotlib.figure import Figure

from jaxflick.cli import main
from jaxflick.hook import critical_loads
from jaxflick.params import EI_EULER_SON, EI_UNWOUND
from jaxflick.plots import fig1_mean


def test_euler_critical_reference_values():
    f_u, m_u = (float(x) for x in critical_loads(EI_UNWOUND, 100e-9))
    f_d, m_d = (float(x) for x in critical_loads(EI_EULER_SON, 100e-9))
    # REFERENCES.md: EI_u -> 35.5 pN, 2262 pN nm; 1e-26 -> 9.87 pN, 628 pN nm
    np.testing.assert_allclose([f_u * 1e12, m_u * 1e21], [35.5, 2262], rtol=2e-3)
    np.testing.assert_allclose([f_d * 1e12, m_d * 1e21], [9.87, 628], rtol=2e-3)


def test_fig1_mean_lines_and_points():
    fig = fig1_mean({"ours": (1.7e-12, 2.4e-18, {"marker": "o"})}, speed=70e-6)
    assert isinstance(fig, Figure)
    ax = fig.axes[0]
    solid, dashed, point = ax.lines[:3]
    x, y = solid.get_data()
    np.testing.assert_allclose(y, 1 - x**2, atol=1e-12)  # F/F_cr + (M/M_cr)^2 = 1
    xd, yd = dashed.get_data()
    s = EI_EULER_SON / EI_UNWOUND
    np.testing.assert_allclose(yd / s + (xd / s) ** 2, 1, atol=1e-12)
    assert dashed.get_linestyle() == "--" and solid.get_linestyle() == "-"
    f_cr, m_cr = (float(x) for x in critical_loads(EI_UNWOUND, 100e-9))
    np.testing.assert_allclose(point.get_data(), [[2.4e-18 / m_cr], [1.7e-12 / f_cr]])


def test_loads_cli_bad_speed(capsys):
    assert main(["loads", "--speed", "-3"]) == 2
    assert "speed" in capsys.readouterr().err


@pytest.mark.slow
def test_loads_cli_and_stage(tmp_path, capsys):
    assert main(["loads", "--speed", "70"]) == 0
    text = capsys.readouterr().out
    assert "regularized Stokeslets" in text and "1D model (lighthill)" in text
    from jaxflick.reproduce import hydrodynamics

    res = hydrodynamics.run(tmp_path, quick=True)
    json.dumps(res)
    assert (tmp_path / "fig1_mean.png").exists()
    assert res["F_ratio_to_1D"]["paper"] == 1.3
    print("stage summary:", {k: v for k, v in res.items() if k != "R_flagellum"})


@pytest.mark.validation
def test_sphere_convergence_fine():
    """Longer sphere series (N to 3200) for the convergence order at eps = 0.35 h."""
    from helpers import convergence_order

    from jaxflick import mesh, stokes

    ex = np.diag(np.asarray(stokes.sphere_resistance(1e-6, 1e-3)))
    hs, et, er = [], [], []
    for n in (400, 800, 1600, 3200):
        pts, _, h = mesh.ellipsoid(1e-6, 1e-6, n)
        d = np.diag(np.asarray(stokes.resistance(pts, 0.35 * h, 1e-3)))
        hs.append(float(h))
        et.append(abs(d[0] / ex[0] - 1))
        er.append(abs(d[3] / ex[3] - 1))
    print("h", hs, "translation errors", et, "order", convergence_order(hs, et))
    print("rotation errors", er, "order", convergence_order(hs, er))
    assert convergence_order(hs, et) > 0.5 and convergence_order(hs, er) > 0.5
