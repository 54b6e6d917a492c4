"""Poincare map of the flagellum orientation, periodic orbits, Floquet multipliers and k_H*.

Paper §III.A (Eq 13, Fig 3): the orbit of the flagellum axis is a fixed point of a
once-per-revolution map; it loses stability at k_H* (the paper finds ~0.552 for the mean
geometry) where a complex pair of multipliers leaves the unit circle (Neimark-Sacker) and the
orbit becomes precession.

Section and chart (singularity-free version of Eq 13): the spin phase gamma is the azimuth
about the body axis x of the flagellum's material y axis u = Q e_y. The dynamics of
`jaxflick.swim` are integrated with gamma as the independent variable (dq/dgamma =
(dq/dt)/(dgamma/dt), with the time as an extra state), from gamma = 0 to 2 pi: exactly one
revolution, no event detection. On the section gamma = 0 the orientation is fixed by the axis r
alone; the chart is c = (r_y, r_z), regular on the axis (unlike the paper's (theta, phi)):
Q = [r, u, r x u] with u = unit(-r_y, r_x, 0). The return map P: c -> c' is differentiable
(diffrax ForwardMode), its fixed point c* is found by optimistix Newton, and the multipliers are
the eigenvalues of jax.jacfwd(P)(c*). k_H* is the root of rho(k_h) - 1 (rho the spectral
radius) by Newton (a bracketing walk down a k_h grid, then Newton steps, in one while loop),
whose derivative d rho/d k_h goes by forward-mode differentiation through the revolution and
by implicit differentiation through c* (optimistix ImplicitAdjoint): no finite differences.
Derivatives of k_H* itself use the implicit function theorem again: `kh_sensitivities`
through any differentiable `build(params) -> Swimmer` (e.g. `geometry_builder`: closed-form
spheroid + RFT), and `kh_sensitivities_stokeslet` through the regularized-Stokeslet mesh and
assembly at a static resolution (`stokeslet_resistances`; the dense solve differentiated by
the exact identity dR = dK^T X + X^T dK - X^T dG X / mu, reusing the LU), with
`kh_star_stokeslet` the matching k_H* for finite-difference checks.

Cross-checks with the paper's own methods (host-side NumPy analysis of `swim.simulate`
trajectories): `line_map` (the 1-D line Poincare map g of §III.A) and `section_points` (direct
long time evolution sampled once per revolution).

Layout: `_map` (section, return map, Floquet, sweep), `_critical` (k_H*, batch,
sensitivities through a `build`), `_stokeslet` (the Stokeslet resistances and sensitivities
through them), `_crosscheck` (line map, section points).
"""

from ._critical import CRITICAL_RESULTS as CRITICAL_RESULTS
from ._critical import GEOMETRY_PARAMETERS as GEOMETRY_PARAMETERS
from ._critical import CriticalResult as CriticalResult
from ._critical import critical_kh as critical_kh
from ._critical import critical_kh_batch as critical_kh_batch
from ._critical import geometry_builder as geometry_builder
from ._critical import kh_sensitivities as kh_sensitivities
from ._crosscheck import LineMap as LineMap
from ._crosscheck import line_map as line_map
from ._crosscheck import section_points as section_points
from ._map import FLOQUET_RESULTS as FLOQUET_RESULTS
from ._map import FloquetResult as FloquetResult
from ._map import PrecessionSweep as PrecessionSweep
from ._map import fixed_point as fixed_point
from ._map import floquet as floquet
from ._map import precession_sweep as precession_sweep
from ._map import return_map as return_map
from ._map import section_orientation as section_orientation
from ._map import spectral_radius as spectral_radius
from ._stokeslet import kh_sensitivities_stokeslet as kh_sensitivities_stokeslet
from ._stokeslet import kh_star_stokeslet as kh_star_stokeslet
from ._stokeslet import stokeslet_resistances as stokeslet_resistances

__all__ = [
    "CRITICAL_RESULTS",
    "CriticalResult",
    "FLOQUET_RESULTS",
    "FloquetResult",
    "LineMap",
    "PrecessionSweep",
    "critical_kh",
    "critical_kh_batch",
    "floquet",
    "fixed_point",
    "geometry_builder",
    "GEOMETRY_PARAMETERS",
    "kh_sensitivities",
    "kh_sensitivities_stokeslet",
    "kh_star_stokeslet",
    "stokeslet_resistances",
    "line_map",
    "precession_sweep",
    "return_map",
    "section_orientation",
    "section_points",
    "spectral_radius",
]
