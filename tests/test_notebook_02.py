"""Execute notebooks/02_hydrodynamics.ipynb in quick mode."""

from pathlib import Path

from helpers import run_notebook


def test_notebook_02_runs():
    nb = run_notebook(Path(__file__).parent.parent / "notebooks" / "02_hydrodynamics.ipynb")
    text = "".join(
        o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
    )
    assert "ratios F" in text and "relative error" in text
