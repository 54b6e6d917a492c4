"""Execute notebooks/03_stability.ipynb in quick mode (JAXFLICK_QUICK=1) and check outputs."""

from pathlib import Path

from helpers import notebook_text, run_notebook

NOTEBOOK = Path(__file__).resolve().parents[1] / "notebooks" / "03_stability.ipynb"


def test_notebook_03_runs():
    """The stability notebook runs; the interpolated |lambda| = 1 crossing lies in the scan
    interval and both figures are drawn."""
    nb = run_notebook(NOTEBOOK, timeout=600)
    text = notebook_text(nb)
    line = next(ln for ln in text.splitlines() if ln.startswith("linear interpolation"))
    k = float(line.split("~")[1])
    assert 0.35 < k < 1.0
    n_png = sum("image/png" in o.get("data", {}) for c in nb.cells for o in c.get("outputs", []))
    assert n_png == 2
