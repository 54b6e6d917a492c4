"""Sensitivities of k_H* through the regularized-Stokeslet resistance assembly.

`stability.kh_sensitivities_stokeslet` = forward-mode autodiff through the Stokeslet mesh,
assembly and LU solve (`stability.stokeslet_resistances`) + the implicit derivative of the
root of rho(k*, p) = 1. Checked against central finite differences at the SAME static
resolution (`stability.kh_star_stokeslet`), so the discretization error cancels and only the
derivative is tested.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from jaxflick import stability as st
from jaxflick.stability._stokeslet import _table1

COARSE = dict(n_body=100, n_rings=60, n_per_ring=4)  # fast test only (below the tube rule)


def _blocks_close(ad, fd, rtol):
    """Compare 6x6 matrices block by block (FU, FO, TU, TO differ by orders of magnitude)."""
    ad, fd = np.asarray(ad), np.asarray(fd)
    worst = 0.0
    for i in (slice(0, 3), slice(3, 6)):
        for j in (slice(0, 3), slice(3, 6)):
            scale = np.max(np.abs(ad[i, j]))
            if scale == 0:
                assert np.max(np.abs(fd[i, j])) == 0
                continue
            worst = max(worst, np.max(np.abs(ad[i, j] - fd[i, j])) / scale)
    assert worst < rtol, worst
    return worst


@pytest.mark.validation
def test_stokeslet_resistance_tangents_match_fd():
    """dR/d ln p by jvp through the Stokeslet assembly vs central differences (coarse mesh).

    h = 1e-4 in ln p: truncation ~h^2 |R'''| / (6 |R'|), 1e-9 to 3e-7 (largest for the pitch,
    observed 2.5e-7), round-off ~cond(G) 1e-16 / h, relative to each block's largest entry;
    1e-6 is the asserted bound.
    """
    R_b, R_f, dR = st.stokeslet_resistances(**COARSE)
    # the O(N^2) adjoint JVP rule equals plain jvp through stokes.*_resistance (LU included)
    R_b2, R_f2, dR2 = st.stokeslet_resistances(derivative="direct", **COARSE)
    assert _blocks_close(R_b, R_b2, 1e-12) >= 0 and _blocks_close(R_f, R_f2, 1e-12) >= 0
    for name in st.GEOMETRY_PARAMETERS:
        for i in (0, 1):
            if np.any(np.asarray(dR2[name][i]) != 0):
                _blocks_close(dR[name][i], dR2[name][i], 1e-12)
    t1, h = _table1(), 1e-4
    for name in st.GEOMETRY_PARAMETERS:
        rp = st.stokeslet_resistances({name: t1[name] * np.exp(h)}, tangents=False, **COARSE)
        rm = st.stokeslet_resistances({name: t1[name] * np.exp(-h)}, tangents=False, **COARSE)
        for i in (0, 1):
            fd = (np.asarray(rp[i]) - np.asarray(rm[i])) / (2 * h)
            if np.all(np.asarray(dR[name][i]) == 0):  # the other surface does not depend on p
                assert np.max(np.abs(fd)) == 0.0, name
            else:
                err = _blocks_close(dR[name][i], fd, 1e-6)
                print(f"dR/dln {name:16s} surface {'body flag'.split()[i]}: rel err {err:.1e}")


def test_stokeslet_sensitivity_bad_input():
    with pytest.raises(ValueError, match="names"):
        st.kh_sensitivities_stokeslet(names=("body_lenght",), **COARSE)
    with pytest.raises(ValueError, match="unknown"):
        st.stokeslet_resistances({"length": 1e-6}, **COARSE)
    with pytest.raises(ValueError, match="n_rings"):
        st.stokeslet_resistances(n_rings=1)


# The slow check runs at the `stokes` default resolution (800 body points, 321 rings x 7), the
# matrices of the full-mode k_H* = 0.550: with the O(N^2) adjoint JVP the six tangents cost
# ~10 s; the run is dominated by compiling the critical-k loop (~2-3 min in all on 2 cores).
RESOLUTION: dict = {}


@pytest.mark.slow
def test_kh_sensitivities_stokeslet_vs_fd():
    """d ln k*/d ln p (autodiff + implicit) vs central FD of ln k* at the same resolution.

    Tolerance rtol 1e-3: the FD step h = 1e-3 in ln p has truncation error ~h^2 ~ 1e-6 and
    round-off ~ (Newton tolerance 1e-10 on k* and fixed-point tolerance 1e-12) / h ~ 1e-7;
    the implicit derivative is exact up to those inner tolerances. Observed (printed):
    3e-7 (body_length), 1e-5 (pitch: its sensitivity is small, -0.019, so the FD truncation
    error ~2e-7 is relatively larger); 1e-3 is the required tolerance.
    """
    t0 = time.perf_counter()
    k_star, sens = st.kh_sensitivities_stokeslet(**RESOLUTION)
    t_ad = time.perf_counter() - t0
    t1, h = _table1(), 1e-3
    print(
        f"\nStokeslet k* = {k_star:.6f} at {RESOLUTION or 'the stokes defaults'} "
        f"(autodiff: {t_ad:.0f} s)"
    )
    for name in ("body_length", "pitch"):
        kp = st.kh_star_stokeslet({name: t1[name] * np.exp(h)}, **RESOLUTION)
        km = st.kh_star_stokeslet({name: t1[name] * np.exp(-h)}, **RESOLUTION)
        fd = (np.log(kp) - np.log(km)) / (2 * h)
        rel = abs(fd - sens[name]) / abs(sens[name])
        print(f"  {name:16s} autodiff {sens[name]:+.6f}  FD {fd:+.6f}  rel diff {rel:.1e}")
        assert rel < 1e-3, (name, sens[name], fd)
    # Same matrices as the reproduce stage's full-mode k_H* (Swimmer.from_params defaults,
    # cached stokes.*_resistance): the traced assembly reproduces it to Newton tolerance.
    from jaxflick import params, swim

    sw = swim.Swimmer.from_params(params.CellBody(), params.Flagellum(), params.Fluid())
    k_ref = float(st.critical_kh(sw).k_h)
    print(f"  critical_kh(Swimmer.from_params(...)) = {k_ref:.8f} (paper ~0.552)")
    assert abs(k_ref - k_star) < 1e-7 * k_star
    k0 = st.kh_star_stokeslet(**RESOLUTION)
    assert abs(k0 - k_star) < 1e-8 * k_star
    print("d ln k*/d ln p (Stokeslet, this resolution):")
    for name, v in sens.items():
        print(f"  {name:16s} {v:+.5f}")
    # Scale invariance: the Stokeslet kernel obeys G(l x, l eps) = G(x, eps) / l and eps
    # follows the mesh spacing, so a uniform dilation of all six lengths scales R_FU, R_FO,
    # R_TO by l, l^2, l^3, which leaves the nondimensional dynamics and hence k* unchanged:
    # k* is homogeneous of degree 0 and (Euler) the six log-sensitivities sum to zero. An
    # independent check of all six, including the four not differenced above.
    total = sum(sens.values())
    print(f"  sum (scale invariance, expect 0): {total:+.2e}")
    assert abs(total) < 1e-7 * max(abs(v) for v in sens.values()) + 1e-9
