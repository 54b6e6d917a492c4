"""Execute notebooks/01_hook.ipynb in quick mode (JAXFLICK_QUICK=1) and check its outputs."""

from pathlib import Path

from helpers import notebook_text, run_notebook

NOTEBOOK = Path(__file__).resolve().parents[1] / "notebooks" / "01_hook.ipynb"


def test_notebook_01_runs():
    """The hook notebook runs top to bottom; its exact-solution check prints an error < 1e-7."""
    nb = run_notebook(NOTEBOOK, timeout=300)
    text = notebook_text(nb)
    line = next(ln for ln in text.splitlines() if ln.startswith("max |d3_ODE - d3_exact| ="))
    assert float(line.split("=")[1]) < 1e-7
    n_png = sum("image/png" in o.get("data", {}) for c in nb.cells for o in c.get("outputs", []))
    assert n_png == 3  # Figs 2, 6, 7
