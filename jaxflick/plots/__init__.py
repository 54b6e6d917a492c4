"""One function per paper figure, each returning a `matplotlib.figure.Figure`.

Figures are built with `matplotlib.figure.Figure` (never pyplot), so no backend or global
state is touched; save with `fig.savefig(path)`.
"""

from ._hydro import fig1_mean as fig1_mean  # noqa: E402
