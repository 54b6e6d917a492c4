"""Execute notebooks/07_flick.ipynb on a tiny coupled swimmer (JAXFLICK_QUICK=1)."""

from pathlib import Path

from helpers import notebook_text, run_notebook


def test_notebook_07_runs():
    nb = run_notebook(Path(__file__).parent.parent / "notebooks" / "07_flick.ipynb")
    text = notebook_text(nb)
    assert "rigid limit" in text and "balance residual" in text and "pN nm" in text
