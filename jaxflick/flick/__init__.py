"""Beyond the paper: the flick itself (paper §IV's open problem).

A rigid ellipsoidal cell body (surface regularized Stokeslets), a flexible hook (a Kirchhoff
rod of `n_hook` segments, EI possibly changing in time) and the flexible flagellum (the rod
of `jaxflick.rod`), all hydrodynamically coupled; the motor torque acts between the body and
the hook base; the whole swimmer is force- and torque-free.

Public API: `flick_swimmer` (build), `FlickSwimmer`, hook stiffness schedules
`ConstantStiffness`, `WindingStiffness`; `initial_state`, `simulate` (`FlickSolution`,
result codes `SIMULATE_RESULTS`), `instantaneous` (`Instant`), `rigid_swimmer`
(`RigidSwimming`), `rigid_flagellum_swimmer` (the paper's Eq 7 swimmer at the same
resolution), `rigid_trajectory` (`RigidMotion`); diagnostics `deflection`, `trajectory`,
`reorientation`, `balance_residual`, `envelope`, `growth_rate`, `onset`, `hook_contact`
(`outside_model`: `run_flick`'s stop), `motor_rate`, `flick_event`, `section_hook_tangent`;
the steric penalty `contact_energy`, `contact_forces`, `contact_jacobian` (their closed-form
derivative), `contact_ramp` (its rounded onset); `run_multiplier` (`RunMultiplier`: the
leading multiplier measured from a run); `run_flick` (one cached run end to end,
`FlickRun`); Floquet analysis of the forward run: `return_map`, `ShapeChart`, `shape_chart`,
`periodic_orbit`, `floquet`, `critical_kh`, `critical_kh_secant`, `with_k_h` and their
results. The motor is a `jaxflick.params.Motor` (torque > 0: forward run; law in Hz).
"""

from ._analysis import RunMultiplier as RunMultiplier
from ._analysis import balance_residual as balance_residual
from ._analysis import deflection as deflection
from ._analysis import envelope as envelope
from ._analysis import flick_event as flick_event
from ._analysis import growth_rate as growth_rate
from ._analysis import hook_contact as hook_contact
from ._analysis import motor_rate as motor_rate
from ._analysis import onset as onset
from ._analysis import outside_model as outside_model
from ._analysis import reorientation as reorientation
from ._analysis import run_multiplier as run_multiplier
from ._analysis import section_hook_tangent as section_hook_tangent
from ._analysis import trajectory as trajectory
from ._dynamics import Instant as Instant
from ._dynamics import body_forces as body_forces
from ._dynamics import initial_state as initial_state
from ._dynamics import instantaneous as instantaneous
from ._dynamics import lab_rod as lab_rod
from ._dynamics import unpack as unpack
from ._floquet import FloquetResult as FloquetResult
from ._floquet import PeriodicOrbit as PeriodicOrbit
from ._floquet import floquet as floquet
from ._floquet import mode_shape as mode_shape
from ._floquet import periodic_orbit as periodic_orbit
from ._model import CONTACT_WIDTH as CONTACT_WIDTH
from ._model import FlickSwimmer as FlickSwimmer
from ._model import contact_energy as contact_energy
from ._model import contact_forces as contact_forces
from ._model import contact_jacobian as contact_jacobian
from ._model import contact_ramp as contact_ramp
from ._model import flick_swimmer as flick_swimmer
from ._model import full_mobility as full_mobility
from ._model import hydro_matrices as hydro_matrices
from ._model import swimmer_rod as swimmer_rod
from ._onset import CriticalResult as CriticalResult
from ._onset import OnsetNotBracketedError as OnsetNotBracketedError
from ._onset import critical_kh as critical_kh
from ._onset import critical_kh_secant as critical_kh_secant
from ._onset import with_k_h as with_k_h
from ._return_map import DEFAULT_PIECES as DEFAULT_PIECES
from ._return_map import DEFAULT_STEPS as DEFAULT_STEPS
from ._return_map import Revolution as Revolution
from ._return_map import ShapeChart as ShapeChart
from ._return_map import return_map as return_map
from ._return_map import shape_chart as shape_chart
from ._rigid import RigidMotion as RigidMotion
from ._rigid import RigidSwimming as RigidSwimming
from ._rigid import rigid_flagellum_swimmer as rigid_flagellum_swimmer
from ._rigid import rigid_swimmer as rigid_swimmer
from ._rigid import rigid_trajectory as rigid_trajectory
from ._run import RESOLUTIONS as RESOLUTIONS
from ._run import RUN_STEPPERS as RUN_STEPPERS
from ._run import FlickRun as FlickRun
from ._run import run_flick as run_flick
from ._simulate import SIMULATE_RESULTS as SIMULATE_RESULTS
from ._simulate import FlickSolution as FlickSolution
from ._simulate import simulate as simulate
from ._stiffness import AbstractHookStiffness as AbstractHookStiffness
from ._stiffness import ConstantStiffness as ConstantStiffness
from ._stiffness import WindingStiffness as WindingStiffness

__all__ = [
    "CONTACT_WIDTH",
    "DEFAULT_PIECES",
    "DEFAULT_STEPS",
    "RESOLUTIONS",
    "RUN_STEPPERS",
    "SIMULATE_RESULTS",
    "FlickRun",
    "FlickSolution",
    "Instant",
    "RigidSwimming",
    "FlickSwimmer",
    "AbstractHookStiffness",
    "ConstantStiffness",
    "WindingStiffness",
    "balance_residual",
    "body_forces",
    "contact_energy",
    "contact_forces",
    "contact_jacobian",
    "contact_ramp",
    "deflection",
    "envelope",
    "flick_event",
    "hook_contact",
    "outside_model",
    "motor_rate",
    "growth_rate",
    "onset",
    "reorientation",
    "RunMultiplier",
    "run_multiplier",
    "section_hook_tangent",
    "run_flick",
    "trajectory",
    "flick_swimmer",
    "full_mobility",
    "hydro_matrices",
    "initial_state",
    "instantaneous",
    "lab_rod",
    "rigid_swimmer",
    "rigid_flagellum_swimmer",
    "rigid_trajectory",
    "RigidMotion",
    "simulate",
    "swimmer_rod",
    "unpack",
    # Floquet analysis of the forward run (_return_map, _floquet, _onset)
    "CriticalResult",
    "OnsetNotBracketedError",
    "FloquetResult",
    "PeriodicOrbit",
    "Revolution",
    "ShapeChart",
    "critical_kh",
    "critical_kh_secant",
    "floquet",
    "mode_shape",
    "periodic_orbit",
    "return_map",
    "shape_chart",
    "with_k_h",
]
