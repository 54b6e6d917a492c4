"""Rigid flagellum on a flexible hook: instantaneous swimming velocities and orientation dynamics.

Paper §II.C, Eqs 6-8 (Jabbarzadeh & Fu; docs/references.md). A rigid cell body (6 x 6
resistance R_c about the attachment point, body frame) and a rigid helical flagellum (6 x 6 R_f
about the same point, in its own frame) are joined at the origin by a hook of neglected
length. Body axis x, body on the -x side, flagellum along +x at rest.

State: the flagellum's orientation relative to the body, a unit quaternion q (the rotation Q
with Q e_x = r, the flagellum axis in the body frame). The paper's polar angles (theta, phi) are
singular on the axis, where the orbits live; they are computed for output only.

At each instant (Eq 6): theta = angle(r, x), M_app = |M_M| theta / alpha_theta and the hook
torque on the body is M_c = M_M x + M_app n, n = unit(x x r) rotated by -phi_M about x, where
phi_M = sgn(M_M) (alpha_phi m + beta_phi), m = M_app / |M_M| (Eq 5). This sense of rotation is
derived from the hook solution (it is the inverse of the hook map: see `LinearHook`), and is
tested against the exact inverse. R_f is rotated into the body frame,
R_f(body) = diag(Q, Q) R_f diag(Q, Q)^T (the helix is not axisymmetric: its spin phase sits in
Q), and the 12 x 12 system of Eq 7 is solved for (V, Omega_c, Omega_f, F_c). The flagellum
moves by the relative angular velocity Omega = Omega_f - Omega_c: dQ/dt = [Omega]_x Q.

Resistance convention: [F; T] = R [U; Omega] with F, T exerted on the fluid (R positive
definite); F_c, M_c are the hook's force and torque on the body (Eq 7).

Internally everything is nondimensional: length unit `Swimmer.length_unit` (1 um), torque unit
|M_M| and time unit tau = R_f[3, 3] / |M_M| (one revolution ~ 2 pi tau); results are in SI.
At fixed k_h the dynamics are linear in M_M, which only sets tau.
"""

from ._hooks import AbstractHookModel as AbstractHookModel
from ._hooks import ExactHook as ExactHook
from ._hooks import LinearHook as LinearHook
from ._hooks import axis_angles as axis_angles
from ._hooks import quaternion_from_axis as quaternion_from_axis
from ._hooks import quaternion_to_matrix as quaternion_to_matrix
from ._simulate import SIMULATE_RESULTS as SIMULATE_RESULTS
from ._simulate import PrecessingWindow as PrecessingWindow
from ._simulate import Trajectory as Trajectory
from ._simulate import precessing_window as precessing_window
from ._simulate import simulate as simulate
from ._swimmer import Swimmer as Swimmer
from ._swimmer import Velocities as Velocities
from ._swimmer import eq7_rates as eq7_rates
from ._swimmer import solve_eq7 as solve_eq7
from ._swimmer import velocities as velocities

__all__ = [
    "AbstractHookModel",
    "ExactHook",
    "LinearHook",
    "Swimmer",
    "Trajectory",
    "Velocities",
    "PrecessingWindow",
    "SIMULATE_RESULTS",
    "precessing_window",
    "axis_angles",
    "eq7_rates",
    "quaternion_from_axis",
    "quaternion_to_matrix",
    "simulate",
    "solve_eq7",
    "velocities",
]
