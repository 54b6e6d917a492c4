"""Python-boundary validation of the hook's nondimensional arguments (before tracing)."""

from __future__ import annotations

import numpy as np

from .._validate import check_finite, check_range, is_concrete

SOLVERS = ("rk4", "diffrax_rk4", "tsit5")


def check_k_h(k_h):
    """`k_h` = EI/(|M_M| L_H) must be finite and > 0."""
    return check_range("k_h", k_h, low=0.0)


def check_m(m, name="m"):
    """`m` = M_app/|M_M| must be finite (any sign)."""
    return check_finite(name, m)


def check_gamma(gamma):
    """`gamma` = GJ/EI must be finite and > 0."""
    return check_range("gamma", gamma, low=0.0)


def check_force(force, name="force"):
    """`force` = F_0 L_H^2/EI: shape (..., 3), finite."""
    shape = np.shape(force)
    if len(shape) == 0 or shape[-1] != 3:
        raise ValueError(
            f"{name} has shape {shape}; expected shape (3,) (or (..., 3)): (F_x, F_y, F_z)"
        )
    return check_finite(name, force)


def check_motor_sign(motor_sign):
    """`motor_sign` = sgn(M_M) must be +1 or -1."""
    if is_concrete(motor_sign):
        arr = np.asarray(motor_sign, dtype=float)
        if not np.all(np.isfinite(arr)) or not np.all(np.abs(arr) == 1.0):
            bad = float(np.ravel(arr)[0])
            raise ValueError(f"motor_sign = {bad!r} is invalid: it must be +1.0 or -1.0")
    return motor_sign


def check_n_steps(n_steps, name="n_steps"):
    """A static positive integer step count."""
    if isinstance(n_steps, bool) or not isinstance(n_steps, (int, np.integer)) or n_steps < 1:
        raise ValueError(f"{name} = {n_steps!r} is invalid: it must be an integer >= 1")
    return int(n_steps)


def check_solver(solver):
    """`solver` must be one of SOLVERS."""
    if solver not in SOLVERS:
        raise ValueError(f"solver = {solver!r} is invalid: it must be one of {SOLVERS}")
    return solver
