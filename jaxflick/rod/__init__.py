"""Flexible flagellum: an extensible Kirchhoff rod (paper Eqs 9-12) in Stokes flow (App. B).

Public API: `Rod` (stiffness + stress-free reference), `helix_rod`, `straight_rod`,
`rod_from_shape`; couplings `AbstractCoupling`, `CentrelineCoupling` (b, Olson et al. 2013),
`SegmentCoupling` (a, the paper's cylinders), `sub_points` and `quadrature_counts` (the
centreline quadrature), `LocalDragCoupling` (c, resistive-force drag;
`local_drag`, `node_lengths`); base motions `AbstractBaseMotion`,
`BaseMotion` (sampled), `SteadyRotation`, `PrecessingRotation` (analytic); time stepping
`simulate` (implicit adaptive, diffrax Kvaerno), `simulate_euler` (explicit reference),
`rosenbrock_solve` (the adaptive Rosenbrock stepper, shared with `jaxflick.flick`);
diagnostics `velocities`, `endpoint_displacement`, `arclength_change`, `rigid_resistance`.
"""

from ._base import AbstractBaseMotion as AbstractBaseMotion
from ._base import BaseMotion as BaseMotion
from ._base import PrecessingRotation as PrecessingRotation
from ._base import SteadyRotation as SteadyRotation
from ._coupling import EPS_FACTOR as EPS_FACTOR
from ._coupling import AbstractCoupling as AbstractCoupling
from ._coupling import CentrelineCoupling as CentrelineCoupling
from ._coupling import SegmentCoupling as SegmentCoupling
from ._coupling import centreline_coupling as centreline_coupling
from ._coupling import centreline_zeta_perp as centreline_zeta_perp
from ._coupling import quadrature_counts as quadrature_counts
from ._coupling import sub_points as sub_points
from ._dynamics import SIMULATE_RESULTS as SIMULATE_RESULTS
from ._dynamics import RodSolution as RodSolution
from ._dynamics import RodState as RodState
from ._dynamics import arclength_change as arclength_change
from ._dynamics import endpoint_displacement as endpoint_displacement
from ._dynamics import initial_state as initial_state
from ._dynamics import rigid_resistance as rigid_resistance
from ._dynamics import rigid_state as rigid_state
from ._dynamics import simulate as simulate
from ._dynamics import simulate_euler as simulate_euler
from ._dynamics import total_load as total_load
from ._dynamics import velocities as velocities
from ._elastic import Rod as Rod
from ._elastic import helix_rod as helix_rod
from ._elastic import rod_from_shape as rod_from_shape
from ._elastic import straight_rod as straight_rod
from ._local_drag import LocalDragCoupling as LocalDragCoupling
from ._local_drag import local_drag as local_drag
from ._local_drag import node_lengths as node_lengths
from ._stepper import CONTROLLERS as CONTROLLERS
from ._stepper import rosenbrock_solve as rosenbrock_solve

__all__ = [
    "AbstractBaseMotion",
    "BaseMotion",
    "PrecessingRotation",
    "SteadyRotation",
    "AbstractCoupling",
    "CentrelineCoupling",
    "EPS_FACTOR",
    "centreline_coupling",
    "SegmentCoupling",
    "centreline_zeta_perp",
    "quadrature_counts",
    "sub_points",
    "LocalDragCoupling",
    "local_drag",
    "node_lengths",
    "RodSolution",
    "SIMULATE_RESULTS",
    "RodState",
    "arclength_change",
    "endpoint_displacement",
    "initial_state",
    "rigid_resistance",
    "rigid_state",
    "simulate",
    "simulate_euler",
    "total_load",
    "velocities",
    "Rod",
    "helix_rod",
    "rod_from_shape",
    "straight_rod",
    "CONTROLLERS",
    "rosenbrock_solve",
]
