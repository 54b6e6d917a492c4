"""Execute notebooks/05_runs_and_fit.ipynb in quick mode."""

from pathlib import Path

from helpers import run_notebook


def test_notebook_05_runs():
    nb = run_notebook(Path(__file__).parent.parent / "notebooks" / "05_runs_and_fit.ipynb")
    text = "".join(
        o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
    )
    assert "synthetic: True" in text
    assert "my_runs.csv, row 2 (line 3), column 'speed_um_per_s'" in text
    assert "ratios Stokeslet/1D" in text and "labels allow" in text
    assert "central difference" in text and "true: EI_u" in text
