"""The Euler/Greenhill buckling criterion of the hook (jaxflick.hook), against a Greenhill
load derived independently here (tridiagonal eigenproblem of the twisted, compressed rod)."""

import numpy as np
import pytest
from scipy.linalg import eigh_tridiagonal

from jaxflick import hook
from jaxflick.params import EI_UNWOUND


def _greenhill_first_load(M, EI=1.0, L=1.0, n=3000):
    """Smallest compressive F with a nonzero solution of EI w'' - i M w' + F w = 0, w(0)=w(L)=0.

    Central finite differences on n interior points turn it into the Hermitian eigenproblem
    (-EI D2 + i M D1) w = F w; a diagonal unitary (phases) makes the tridiagonal matrix real
    symmetric with off-diagonals |a|. Second-order error, removed by Richardson (n, 2n).
    """

    def lowest(n):
        h = L / (n + 1)
        off = abs(complex(-EI / h**2, M / (2 * h)))
        diag = np.full(n, 2 * EI / h**2)
        return eigh_tridiagonal(
            diag, np.full(n - 1, off), eigvals_only=True, select="i", select_range=(0, 0)
        )[0]

    f1, f2 = lowest(n), lowest(2 * n + 1)  # h halves exactly: (n+1) -> 2(n+1)
    return (4 * f2 - f1) / 3


def test_euler_criterion_matches_greenhill_derivation():
    """F_crit(M) from the linearized rod equals the criterion's boundary to 1e-6 (relative)."""
    EI, L = 1.0, 1.0
    f_cr, m_cr = (float(x) for x in hook.critical_loads(EI, L))
    for M in (0.0, 0.3 * m_cr, 0.6 * m_cr, 0.9 * m_cr):
        F = _greenhill_first_load(M, EI, L)
        crit = float(hook.euler_criterion(F, M, EI, L))
        print(f"M/M_cr = {M / m_cr:.1f}: F_buckle/F_cr = {F / f_cr:.8f}, criterion = {crit:.8f}")
        assert abs(crit - 1.0) < 1e-6


def test_euler_constants_for_the_hook():
    """EI_u = 3.6e-26 N m^2, L_H = 100 nm: F_cr = 35.5 pN, M_cr = 2262 pN nm (docs/references.md).

    Tolerance: the quoted rounding (0.05 pN, 0.5 pN nm); also EI = 1e-26: 9.87 pN, 628 pN nm.
    """
    f_cr, m_cr = hook.critical_loads(EI_UNWOUND, 100e-9)
    assert abs(float(f_cr) * 1e12 - 35.5) < 0.05
    assert abs(float(m_cr) * 1e21 - 2262) < 0.5
    f_cr, m_cr = hook.critical_loads(1e-26, 100e-9)
    assert abs(float(f_cr) * 1e12 - 9.87) < 0.005
    assert abs(float(m_cr) * 1e21 - 628) < 0.5
    assert float(
        hook.euler_criterion(0.0, 2 * np.pi * EI_UNWOUND / 100e-9, EI_UNWOUND, 100e-9)
    ) == pytest.approx(1.0, rel=1e-14)


def test_euler_load_scale_reaches_the_line():
    """q from `euler_load_scale` puts (q F, q M) on the Greenhill line (1e-12), and the limits:
    pure compression q = F_cr/F, pure torque q = M_cr/|M|, tension without torque inf."""
    EI, L = EI_UNWOUND, 100e-9
    f_cr, m_cr = (float(x) for x in hook.critical_loads(EI, L))
    for F, M in ((1.7e-12, 2.48e-18), (-0.5e-12, 1e-18), (30e-12, 0.0), (0.0, -3e-18)):
        q = float(hook.euler_load_scale(F, M, EI, L))
        assert float(hook.euler_criterion(q * F, q * M, EI, L)) == pytest.approx(1.0, abs=1e-12)
    assert float(hook.euler_load_scale(30e-12, 0.0, EI, L)) == pytest.approx(f_cr / 30e-12)
    assert float(hook.euler_load_scale(0.0, -3e-18, EI, L)) == pytest.approx(m_cr / 3e-18)
    assert float(hook.euler_load_scale(-1e-12, 0.0, EI, L)) == np.inf
