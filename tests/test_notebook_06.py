"""Execute notebooks/06_api_tour.ipynb in quick mode and check what it prints."""

import re
from pathlib import Path

from helpers import run_notebook

NOTEBOOK = Path(__file__).resolve().parents[1] / "notebooks" / "06_api_tour.ipynb"


def test_notebook_06_runs():
    nb = run_notebook(NOTEBOOK, timeout=600)
    text = "\n".join(o.get("text", "") for c in nb.cells for o in c.get("outputs", []))
    auto, fd = map(float, re.search(r"autodiff (\S+)\s+finite difference (\S+)", text).groups())
    assert abs(auto - fd) < 1e-6 * abs(fd)
    k_star = float(re.search(r"k_H\* = (\S+)", text).group(1))
    assert 0.25 < k_star < 2.0
    assert "SYNTHETIC" in text
