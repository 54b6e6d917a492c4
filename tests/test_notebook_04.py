"""Execute notebooks/04_flexible_flagellum.ipynb on a small rod (JAXFLICK_QUICK=1)."""

from pathlib import Path

from helpers import run_notebook


def test_notebook_04_runs():
    nb = run_notebook(Path(__file__).parent.parent / "notebooks" / "04_flexible_flagellum.ipynb")
    text = "".join(
        o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
    )
    assert "stress-free helix" in text and "implicit steps" in text
