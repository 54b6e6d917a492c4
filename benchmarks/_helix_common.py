"""Shared by benchmarks/helix.py and its report: constants, the results file, the helix."""

import json
import os

import jax.numpy as jnp
import numpy as np

MU = 1e-3
RH = 1e-6  # helix radius (m); all coefficients are reported in units of mu R^k
DENSE_MAX = 4200  # tube points solved by the float64 LU; larger: stokes "refined"
STUDY_NPR = (5, 6, 7, 8, 9, 10, 12, 14, 16)
STUDY_FAMILIES = ("ratio=0.44", "c=0.5", "ratio=0.35")
HERE = os.path.dirname(os.path.abspath(__file__))
JSON = os.path.join(HERE, "results_helix.json")


def load():
    if os.path.exists(JSON):
        with open(JSON) as fh:
            return json.load(fh)
    return {}


def save(key, value):
    import fcntl
    import tempfile

    with open(os.path.join(tempfile.gettempdir(), "jaxflick_results_helix.lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # stages may run side by side
        data = load()
        data[key] = value
        with open(JSON, "w") as fh:
            json.dump(data, fh, indent=1, sort_keys=True)


def nondim6(r6):
    """6 x 6 resistance in SI -> units of mu R (F/U), mu R^2 (F/Omega, T/U), mu R^3 (T/Omega)."""
    k = np.array([1, 1, 1, 2, 2, 2])
    return np.asarray(r6) / (MU * RH ** (k[:, None] + k[None, :] - 1))


def symmetry_frame(r6, pitch, axial):
    """The 6 x 6 (about the centre) in the frame (x, n, x cross n), n the helix's two-fold axis
    (through the centre, perpendicular to x, towards the centreline's midpoint). Rotation by
    pi about n maps the helix onto itself, so entries (x, n), (n, x), (n, x cross n) and
    (x cross n, n) of each 3 x 3 block vanish for the continuous helix (`SYM_ZERO`)."""
    th = 2 * np.pi / pitch * axial / 2
    q = np.array([[1.0, 0, 0], [0, np.cos(th), -np.sin(th)], [0, np.sin(th), np.cos(th)]])
    p = np.kron(np.eye(2), q)
    return p @ np.asarray(r6) @ p.T


_S = np.array([-1, 1, -1, -1, 1, -1])
SYM_ZERO = np.outer(_S, _S) < 0  # zero by the two-fold symmetry, in `symmetry_frame`


def helix(pitch, axial, n):
    """Untapered left-handed helix: points, unit tangents at n uniform arclengths; length."""
    k = 2 * np.pi / pitch
    c = 1 / np.sqrt(1 + (k * RH) ** 2)
    length = axial / c
    s = np.linspace(0.0, length, n)
    x = s * c
    pts = np.stack([x, RH * np.cos(k * x), -RH * np.sin(k * x)], 1)
    tan = np.stack(
        [np.full_like(x, c), -RH * k * c * np.sin(k * x), -RH * k * c * np.cos(k * x)], 1
    )
    return pts, tan, length


def helix_curve(pitch, axial):
    k = 2 * np.pi / pitch
    c = 1 / np.sqrt(1 + (k * RH) ** 2)

    def curve(s):
        x = s * c
        return jnp.stack([x, RH * jnp.cos(k * x), -RH * jnp.sin(k * x)])

    return curve, axial / c


ISSUE = dict(pitch=9.81 * RH, axial=20.6 * RH, a=0.063 * RH)
PITCHES = (2, 4, 6, 8, 10, 12, 16)
SENSITIVITY = (
    ("Table I", {}, {}),
    ("pitch 1.61 um (0.113 um = 7% of pitch)", dict(pitch=1.61e-6), {}),
    ("helix radius 0.20 um", dict(helix_radius=0.20e-6), {}),
    ("helix radius 0.25 um", dict(helix_radius=0.25e-6), {}),
    ("contour length 6 um", dict(length=6e-6), {}),
    ("body 2.4 x 0.9 um", {}, dict(length=2.4e-6, width=0.9e-6)),
    ("filament radius 0.010 um", dict(filament_radius=0.010e-6), {}),
)
