"""The 1D resistive-force model (Son et al. 2013): formulas, handedness, force balance."""

import jax
import numpy as np
import pytest

from jaxflick import CellBody, Flagellum, Fluid, rft, stokes


def test_coefficients_formulas():
    f, fl = Flagellum(), Fluid()
    p, r, mu = 1.49e-6, 0.016e-6, 1e-3
    gh = rft.drag_coefficients(f, fl, "gray-hancock")
    np.testing.assert_allclose(
        gh,
        [2 * np.pi * mu / (np.log(2 * p / r) - 0.5), 4 * np.pi * mu / (np.log(2 * p / r) - 0.5)],
        rtol=1e-14,
    )
    li = rft.drag_coefficients(f, fl, "lighthill")
    np.testing.assert_allclose(
        li,
        [2 * np.pi * mu / np.log(0.18 * p / r), 4 * np.pi * mu / (np.log(0.18 * p / r) + 0.5)],
        rtol=1e-14,
    )


@pytest.mark.parametrize("coef", ["gray-hancock", "lighthill"])
def test_abd_match_local_rft_of_nearly_untapered_helix(coef):
    """A, B, D equal the local-drag 6 x 6 of the centreline when the taper is negligible.

    With taper = 30 (k_E = 30 k) the amplitude reaches R within ~0.02 um of axial distance,
    but along a nearly radial lead-in of contour length ~R = 0.14 um (2.7% of L), which the
    uniform-helix formulas do not have: measured differences 0.4-1.0%; tolerance 2%.
    """
    turn = np.hypot(1.49e-6, 2 * np.pi * 0.14e-6)  # contour length of one turn
    f = Flagellum(taper=30.0, length=3 * turn)
    h = rft.helix_resistance(f, Fluid(), coef)
    r = np.asarray(rft.centreline_resistance(f, Fluid(), coef, n=4000))
    np.testing.assert_allclose(
        [r[0, 0], r[0, 3], r[3, 3]], [float(h.A), float(h.B), float(h.D)], rtol=2e-2
    )
    assert r[0, 3] > 0  # left-handed helix spun about +x pushes fluid toward +x


def test_loads_force_balance():
    body, f, fl = CellBody(), Flagellum(), Fluid()
    u = 70e-6
    out = rft.loads_at_speed(body, f, fl, u)
    zeta = float(stokes.spheroid_resistance(body, fl, "center")[0, 0])
    np.testing.assert_allclose(float(out.F_x), zeta * u, rtol=1e-12)  # hook force = body drag
    # force balance on the flagellum: thrust B omega - A U equals the body drag
    thrust = float(out.B * out.omega - out.A * u)
    np.testing.assert_allclose(thrust, float(out.F_x), rtol=1e-12)
    np.testing.assert_allclose(float(out.M_x), float(out.D * out.omega - out.B * u), rtol=1e-12)
    print(
        f"1D model at 70 um/s: F_x = {float(out.F_x) * 1e12:.3f} pN, "
        f"M_x = {float(out.M_x) * 1e21:.0f} pN nm (paper's 1D range over runs: 0.3-1.3 pN, "
        "300-1200 pN nm)"
    )
    assert 0.3e-12 < float(out.F_x) < 1.3e-12 and 300e-21 < float(out.M_x) < 1300e-21


def test_linear_in_speed_and_differentiable():
    body, f, fl = CellBody(), Flagellum(), Fluid()
    a = rft.loads_at_speed(body, f, fl, 30e-6, "lighthill")
    b = rft.loads_at_speed(body, f, fl, 60e-6, "lighthill")
    np.testing.assert_allclose(float(b.M_x), 2 * float(a.M_x), rtol=1e-12)
    g = jax.grad(lambda R: rft.loads_at_speed(body, Flagellum(helix_radius=R), fl, 60e-6).M_x)(
        0.14e-6
    )
    h = 1e-12
    fd = (
        float(rft.loads_at_speed(body, Flagellum(helix_radius=0.14e-6 + h), fl, 60e-6).M_x)
        - float(rft.loads_at_speed(body, Flagellum(helix_radius=0.14e-6 - h), fl, 60e-6).M_x)
    ) / (2 * h)
    np.testing.assert_allclose(float(g), fd, rtol=1e-5)


def test_spin_drag_adds_the_filament_rotation():
    """spin_drag adds xi_rot int t t^T ds to the rotation block only: trace 4 pi mu r^2 L."""
    f, fl = Flagellum(), Fluid()
    r0 = np.asarray(rft.centreline_resistance(f, fl, n=64))
    r1 = np.asarray(rft.centreline_resistance(f, fl, n=64, spin_drag=True))
    d = r1 - r0
    np.testing.assert_allclose(d[:3], 0.0, atol=1e-13 * np.abs(r0[:3]).max())
    np.testing.assert_allclose(d[3:, :3], 0.0, atol=1e-13 * np.abs(r0[3:, :3]).max())
    xi_rot = 4 * np.pi * float(fl.viscosity) * float(f.filament_radius) ** 2
    np.testing.assert_allclose(np.trace(d), xi_rot * float(f.length), rtol=1e-9)
    with pytest.raises(ValueError, match="n >= 16"):
        rft.centreline_resistance(f, fl, n=8)
