"""One function per paper figure, each returning a `matplotlib.figure.Figure`.

Figures are built with `matplotlib.figure.Figure` (never pyplot), so no backend or global
state is touched; save with `fig.savefig(path)`. `frame_figure`, `write_movie`,
`write_flick_movie` and `write_run_movie` draw one frame or write a movie of a rod run.
"""

from ._flick import fig_flick_deflection as fig_flick_deflection
from ._flick import fig_flick_floquet as fig_flick_floquet
from ._flick import fig_flick_reorientation as fig_flick_reorientation
from ._flick import fig_flick_trajectory as fig_flick_trajectory
from ._flick import write_flick_movie as write_flick_movie
from ._flick import write_run_movie as write_run_movie
from ._hook import fig2_hook_shape as fig2_hook_shape
from ._hook import fig6_linear_response as fig6_linear_response
from ._hook import fig7_force_effect as fig7_force_effect
from ._hydro import fig1_mean as fig1_mean
from ._rod import fig4 as fig4
from ._rod import frame_figure as frame_figure
from ._rod import write_movie as write_movie
from ._runs import fig1_runs as fig1_runs
from ._runs import fig5_runs as fig5_runs
from ._runs import fig_fit_recovery as fig_fit_recovery
from ._stability import fig3 as fig3
from ._sweep import fig_sweep as fig_sweep
