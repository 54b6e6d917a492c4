"""The problems of benchmarks/peers.py shared by both codes: Table I flagellum constants (SI and
PyElastica's um / ms / pN units), the arc of Problem 1 and the tip diagnostics."""

import time

import jax
import numpy as np

import jaxflick  # noqa: F401
from jaxflick import rft
from jaxflick.params import Flagellum, Fluid

FL = Flagellum()
MU = 1e-3
A = float(FL.filament_radius)
L = float(FL.length)
EI, GJ, EA, GA = (float(v) for v in (FL.EI, FL.GJ, FL.EA, FL.GA))
ZPAR, ZPERP = (float(z) for z in rft.drag_coefficients(FL, Fluid(MU)))
ZROT = 4 * np.pi * MU * A**2
FREQ = 1000.0  # rev/s
OMEGA = 2 * np.pi * FREQ
NREV = 20
EZ = np.array([0.0, 0.0, 1.0])
# PyElastica's input checks use an absolute tolerance (2e-12): it runs in um, ms, pN (mass unit
# pN ms^2 / um = 1e-12 kg, density unit 1e6 kg/m^3, viscosity unit 1e-3 Pa s)
UL, UT, UF = 1e-6, 1e-3, 1e-12
UM_ = UF * UT**2 / UL
PE = dict(
    EI=EI / (UF * UL**2),
    GJ=GJ / (UF * UL**2),
    EA=EA / UF,
    GA=GA / UF,
    A=A / UL,
    L=L / UL,
    ZPAR=ZPAR / (UF * UT / UL**2),
    ZPERP=ZPERP / (UF * UT / UL**2),
    ZROT=ZROT / (UF * UT),
)


def arc_nodes(n):
    """Nodes (n+1, 3) on a circle of radius L / (pi/2), chords L / n, symmetric about the y
    axis (midpoint at the origin, midpoint tangent e_x), and the node angles (n+1,)."""
    rc = L / (np.pi / 2)
    dphi = 2 * np.arcsin(L / n / (2 * rc))
    phi = (np.arange(n + 1) - n / 2) * dphi
    x = np.stack([rc * np.sin(phi), rc * (1 - np.cos(phi)), 0 * phi], 1)
    return x, phi


def tip_coords(xs):
    """Tip minus midpoint (T, 2): components along the midpoint tangent and its normal."""
    xs = np.asarray(xs)
    c = (xs.shape[1] - 1) // 2
    t = xs[:, c + 1] - xs[:, c - 1]
    t = t / np.linalg.norm(t, axis=1, keepdims=True)
    nrm = np.cross(EZ, t)
    d = xs[:, -1] - xs[:, c]
    return np.stack([np.sum(d * t, 1), np.sum(d * nrm, 1)], 1)


def traj_error(xs, ref_tip, delta0):
    """Largest |tip(t) - tip_ref(t)| / delta_0 over the save times."""
    return float(np.max(np.linalg.norm(tip_coords(xs) - ref_tip, axis=1)) / delta0)


def _timed(f):
    t0 = time.perf_counter()
    out = f()
    jax.block_until_ready(out)
    return out, time.perf_counter() - t0
