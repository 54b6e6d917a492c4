"""The flagellar hook as an inextensible Kirchhoff rod (paper §II.A-B, Eqs 1-5, Appendix A).

Nondimensional core (unit length L_H, unit force EI/L_H^2, unit moment EI/L_H; k_h =
EI/(|M_M| L_H), m = M_app/|M_M|, moment at s = 0 M(0) = (motor_sign x + m z)/k_h, initial frame
d1 = y, d2 = z, d3 = x):

- `solve`, `end_angles`: Eq 3 integrated from s = 0 (classical RK4 as a lax.scan by default;
  diffrax RK4 or adaptive Tsit5 as options); end angles of d3(L_H) as in Fig 2.
- `exact_end_direction` (F_0 = 0, GJ = EI: a Rodrigues rotation), its inverse
  `exact_bending_torque` (Newton, implicit derivatives) and `exact_fold` (the largest tilt the
  inverse reaches on its principal branch).
- `linear_response` (Eqs 4-5, fitted as in Appendix A; anchored or free-intercept lines),
  `linear_fit_data` (the fits with their data and errors), `paper_coefficients` (Eq A1, for
  comparison only).
- `euler_criterion`, `critical_loads`, `euler_load_scale`: static Euler/Greenhill buckling (SI).
- SI wrappers: `deflection` (a `params.Hook` with torques in N m and force in N) and
  `force_effect` (Fig 7).
"""

from ._dimensional import Deflection as Deflection
from ._dimensional import ForceEffect as ForceEffect
from ._dimensional import deflection as deflection
from ._dimensional import force_effect as force_effect
from ._euler import critical_loads as critical_loads
from ._euler import euler_criterion as euler_criterion
from ._euler import euler_load_scale as euler_load_scale
from ._exact import exact_bending_torque as exact_bending_torque
from ._exact import exact_end_direction as exact_end_direction
from ._exact import exact_fold as exact_fold
from ._linear import linear_fit_data as linear_fit_data
from ._linear import linear_response as linear_response
from ._linear import paper_coefficients as paper_coefficients
from ._rod import RK4 as RK4
from ._rod import SOLVE_RESULTS as SOLVE_RESULTS
from ._rod import HookSolution as HookSolution
from ._rod import angles_from_direction as angles_from_direction
from ._rod import end_angles as end_angles
from ._rod import solve as solve

__all__ = [
    "Deflection",
    "deflection",
    "ForceEffect",
    "force_effect",
    "HookSolution",
    "SOLVE_RESULTS",
    "RK4",
    "angles_from_direction",
    "critical_loads",
    "end_angles",
    "euler_criterion",
    "euler_load_scale",
    "exact_bending_torque",
    "exact_end_direction",
    "exact_fold",
    "linear_fit_data",
    "linear_response",
    "paper_coefficients",
    "solve",
]
