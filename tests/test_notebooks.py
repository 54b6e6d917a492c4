"""Every notebook in notebooks/ runs top to bottom in quick mode (JAXFLICK_QUICK=1), and prints
what it promises. One parametrised test (validation tier: each notebook compiles its own
programs in a fresh kernel, minutes in all); a new notebook needs a row in CHECKS."""

import re
from pathlib import Path

import pytest
from helpers import notebook_text, run_notebook

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"


def _n_png(nb):
    return sum("image/png" in o.get("data", {}) for c in nb.cells for o in c.get("outputs", []))


def _check_01(nb, text):
    line = next(ln for ln in text.splitlines() if ln.startswith("max |d3_ODE - d3_exact| ="))
    assert float(line.split("=")[1]) < 1e-7  # the exact rotation solution
    assert _n_png(nb) == 3  # Figs 2, 6, 7


def _check_02(nb, text):
    assert "ratios F" in text and "relative error" in text


def _check_03(nb, text):
    line = next(ln for ln in text.splitlines() if ln.startswith("linear interpolation"))
    assert 0.35 < float(line.split("~")[1]) < 1.0  # the |lambda| = 1 crossing in the scan
    assert _n_png(nb) == 2


def _check_04(nb, text):
    assert "stress-free helix" in text and "implicit steps" in text


def _check_05(nb, text):
    assert "synthetic: True" in text
    assert "my_runs.csv, row 2 (line 3), column 'speed_um_per_s'" in text
    assert "ratios Stokeslet/1D" in text and "labels allow" in text
    assert "central difference" in text and "true: EI_u" in text


def _check_06(nb, text):
    auto, fd = map(float, re.search(r"autodiff (\S+)\s+finite difference (\S+)", text).groups())
    assert abs(auto - fd) < 1e-6 * abs(fd)
    assert 0.25 < float(re.search(r"k_H\* = (\S+)", text).group(1)) < 2.0
    assert "SYNTHETIC" in text


def _check_07(nb, text):
    assert "rigid limit" in text and "balance residual" in text and "pN nm" in text
    assert "rigid k_H* of the same discretization" in text


CHECKS = {
    "01_hook.ipynb": _check_01,
    "02_hydrodynamics.ipynb": _check_02,
    "03_stability.ipynb": _check_03,
    "04_flexible_flagellum.ipynb": _check_04,
    "05_runs_and_fit.ipynb": _check_05,
    "06_api_tour.ipynb": _check_06,
    "07_flick.ipynb": _check_07,
}


def test_every_notebook_is_checked():
    assert sorted(p.name for p in NOTEBOOKS.glob("*.ipynb")) == sorted(CHECKS)


@pytest.mark.validation
@pytest.mark.parametrize("name", sorted(CHECKS))
def test_notebook_runs(name):
    nb = run_notebook(NOTEBOOKS / name, timeout=900)
    CHECKS[name](nb, notebook_text(nb))
