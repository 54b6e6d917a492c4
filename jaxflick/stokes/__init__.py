"""Regularized-Stokeslet hydrodynamics: pair kernels, assembly, resistance matrices, swimmer.

Kernels (`_kernels`): Cortez, Fauci & Medovikov (2005); Olson, Lim & Cortez (2013). Assembly
and solves (`_assembly`): dense jit-compiled 3N x 3N matrix, blocked matrix-free operator with
lineax GMRES. Rigid bodies (`_resistance`): 6 x 6 resistance matrices, mobility solves and the
Oberbeck / Chwang-Wu closed form. The swimmer (`_swimmer`): cell body and flagellum matrices
about the attachment point (Eq 7) and the free swimmer with full interaction (§I.A).
"""

from ._assembly import assemble as assemble
from ._assembly import check_points as check_points
from ._assembly import matvec as matvec
from ._assembly import operator as operator
from ._assembly import pair_eps as pair_eps
from ._assembly import solve as solve
from ._kernels import BlobCoefficients as BlobCoefficients
from ._kernels import blob_coefficients as blob_coefficients
from ._kernels import cross_matrix as cross_matrix
from ._kernels import dipole as dipole
from ._kernels import rotlet as rotlet
from ._kernels import stokeslet as stokeslet
from ._resistance import dense_resistance as dense_resistance
from ._resistance import is_spd as is_spd
from ._resistance import resistance as resistance
from ._resistance import rigid_forces as rigid_forces
from ._resistance import rigid_modes as rigid_modes
from ._resistance import rigid_node_modes as rigid_node_modes
from ._resistance import rigid_velocities as rigid_velocities
from ._resistance import shift_resistance as shift_resistance
from ._resistance import sphere_resistance as sphere_resistance
from ._resistance import spheroid_coefficients as spheroid_coefficients
from ._resistance import spheroid_resistance as spheroid_resistance
from ._swimmer import BODY_EPS_RATIO as BODY_EPS_RATIO
from ._swimmer import DEFAULT_N_BODY as DEFAULT_N_BODY
from ._swimmer import DEFAULT_N_PER_RING as DEFAULT_N_PER_RING
from ._swimmer import FLAGELLUM_EPS_RATIO as FLAGELLUM_EPS_RATIO
from ._swimmer import SwimmerSolution as SwimmerSolution
from ._swimmer import body_points as body_points
from ._swimmer import body_resistance as body_resistance
from ._swimmer import default_rings as default_rings
from ._swimmer import flagellum_points as flagellum_points
from ._swimmer import flagellum_resistance as flagellum_resistance
from ._swimmer import free_swimmer as free_swimmer
from ._swimmer import loads_at_speed as loads_at_speed
from ._swimmer import rotate_x as rotate_x

__all__ = [
    "BlobCoefficients",
    "blob_coefficients",
    "assemble",
    "matvec",
    "operator",
    "solve",
    "pair_eps",
    "check_points",
    "stokeslet",
    "rotlet",
    "dipole",
    "cross_matrix",
    "resistance",
    "rigid_modes",
    "rigid_node_modes",
    "dense_resistance",
    "rigid_forces",
    "rigid_velocities",
    "shift_resistance",
    "sphere_resistance",
    "spheroid_resistance",
    "spheroid_coefficients",
    "is_spd",
    "body_resistance",
    "default_rings",
    "flagellum_resistance",
    "SwimmerSolution",
    "free_swimmer",
    "loads_at_speed",
    "body_points",
    "flagellum_points",
    "rotate_x",
    "BODY_EPS_RATIO",
    "FLAGELLUM_EPS_RATIO",
    "DEFAULT_N_BODY",
    "DEFAULT_N_PER_RING",
]
