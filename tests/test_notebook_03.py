"""Execute notebooks/03_stability.ipynb in quick mode (JAXFLICK_QUICK=1) and check outputs."""

from pathlib import Path

from helpers import run_notebook

NOTEBOOK = Path(__file__).resolve().parents[1] / "notebooks" / "03_stability.ipynb"


def _text(nb):
    out = []
    for cell in nb.cells:
        for o in cell.get("outputs", []):
            out.append(o.get("text", ""))
            out.append(str(o.get("data", {}).get("text/plain", "")))
    return "\n".join(out)


def test_notebook_03_runs():
    """The stability notebook runs; the interpolated |lambda| = 1 crossing lies in the scan
    interval and both figures are drawn."""
    nb = run_notebook(NOTEBOOK, timeout=600)
    text = _text(nb)
    line = next(ln for ln in text.splitlines() if ln.startswith("linear interpolation"))
    k = float(line.split("~")[1])
    assert 0.35 < k < 1.0
    n_png = sum("image/png" in o.get("data", {}) for c in nb.cells for o in c.get("outputs", []))
    assert n_png == 2
