"""Stage "hydrodynamics": resistance matrices, Table I swimmer loads, Fig 1 mean-geometry panel.

Writes `fig1_mean.png` and `resistance_matrices.npz` into `out`. The swimming speed of the
mean geometry is a choice, 70 um/s (a typical forward-run speed of V. alginolyticus, inside the
25-110 um/s span of the runs); say so wherever it is used.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._io import save_figure

TYPICAL_SPEED = 70e-6


def mean_swimmer(speed=TYPICAL_SPEED, *, phases=(0.0,), n_body=None, n_per_ring=None):
    """Loads of the Table I swimmer at `speed` from both models (dict of floats, SI and derived)."""
    from .. import rft, stokes
    from ..params import CellBody, Flagellum, Fluid

    body, flag, fluid = CellBody(), Flagellum(), Fluid()
    kw = {}
    if n_body is not None:
        kw["n_body"] = n_body
    if n_per_ring is not None:
        kw["n_per_ring"] = n_per_ring
    ours = stokes.loads_at_speed(body, flag, fluid, speed, phases=phases, **kw)
    gh = rft.loads_at_speed(body, flag, fluid, speed, "gray-hancock")
    li = rft.loads_at_speed(body, flag, fluid, speed, "lighthill")
    return {
        "speed": float(speed),
        "F_x": float(ours.F_x),
        "M_x": float(ours.M_x),
        "omega": float(ours.omega),
        "body_rate": float(ours.angular_velocity[0]),
        "distance_per_motor_turn": float(ours.distance_per_motor_turn),
        "distance_per_flagellar_turn": float(ours.distance_per_flagellar_turn),
        "phase_spread": [float(v) for v in np.asarray(ours.phase_spread)],
        "rft_gh": {k: float(getattr(gh, k)) for k in ("F_x", "M_x", "omega", "motor_rate")},
        "rft_lighthill": {k: float(getattr(li, k)) for k in ("F_x", "M_x", "omega", "motor_rate")},
    }


def run(out: Path, quick: bool) -> dict:
    """Compute the stage's numbers and figure into `out`; return summary entries (floats)."""
    from .. import mesh, stokes
    from ..hook import critical_loads, euler_load_scale
    from ..params import EI_EULER_SON, EI_UNWOUND, CellBody, Flagellum, Fluid, Hook
    from ..plots import fig1_mean

    out = Path(out)
    body, flag, fluid = CellBody(), Flagellum(), Fluid()
    rc = np.asarray(stokes.body_resistance(body, fluid))
    rc_exact = np.asarray(stokes.spheroid_resistance(body, fluid))
    rf = np.asarray(stokes.flagellum_resistance(flag, fluid))
    np.savez(out / "resistance_matrices.npz", R_body=rc, R_body_oberbeck=rc_exact, R_flagellum=rf)
    phases = (0.0,) if quick else (0.0, np.pi / 2, np.pi, 3 * np.pi / 2)
    m = mean_swimmer(TYPICAL_SPEED, phases=phases)
    hook_length = Hook().length
    f_cr, m_cr = (float(x) for x in critical_loads(EI_UNWOUND, hook_length))
    points = {
        "regularized Stokeslets (filled)": (m["F_x"], m["M_x"], {"marker": "o", "color": "C3"}),
        "1D model, Gray-Hancock (open)": (
            m["rft_gh"]["F_x"],
            m["rft_gh"]["M_x"],
            {"marker": "o", "mfc": "none", "color": "C3"},
        ),
        "1D model, Lighthill (open)": (
            m["rft_lighthill"]["F_x"],
            m["rft_lighthill"]["M_x"],
            {"marker": "s", "mfc": "none", "color": "C3"},
        ),
    }
    fig = fig1_mean(points, ei=EI_UNWOUND, ei_dashed=EI_EULER_SON, speed=TYPICAL_SPEED)
    save_figure(fig, out / "fig1_mean.png", dpi=120)
    rel = (
        np.diag(stokes.shift_resistance(rc, np.zeros(3), [-body.a - mesh.DEFAULT_GAP, 0, 0]))
        / np.diag(stokes.spheroid_resistance(body, fluid, "center"))
        - 1
    )
    note_speed = f"Table I mean geometry at a chosen typical speed {TYPICAL_SPEED * 1e6:.0f} um/s"
    # Loads at the chosen speed are reported as values; compared with the paper's load ranges
    # they would only restate the choice of speed. The ratios to the 1D model do not depend on it.
    f_ratio = m["F_x"] / m["rft_gh"]["F_x"]
    m_ratio = m["M_x"] / m["rft_gh"]["M_x"]
    return {
        "figures": ["fig1_mean.png"],
        "speed_um_s": TYPICAL_SPEED * 1e6,
        "body_resistance_rel_error_vs_oberbeck": [float(v) for v in rel],
        "R_body_diag": [float(v) for v in np.diag(rc)],
        "R_flagellum": rf.tolist(),
        "F_x_pN": m["F_x"] * 1e12,
        "M_x_pNnm": m["M_x"] * 1e21,
        "M_over_F_um": m["M_x"] / m["F_x"] * 1e6,
        "omega_rad_s": m["omega"],
        "body_counter_rotation_rad_s": m["body_rate"],
        "phase_spread_speed_F_M": m["phase_spread"],
        "F_x_1D_gray_hancock_pN": m["rft_gh"]["F_x"] * 1e12,
        "M_x_1D_gray_hancock_pNnm": m["rft_gh"]["M_x"] * 1e21,
        "F_x_1D_lighthill_pN": m["rft_lighthill"]["F_x"] * 1e12,
        "M_x_1D_lighthill_pNnm": m["rft_lighthill"]["M_x"] * 1e21,
        "F_over_Fcr_EIu": m["F_x"] / f_cr,
        "M_over_Mcr_EIu": m["M_x"] / m_cr,
        "euler_EIu": m["F_x"] / f_cr + (m["M_x"] / m_cr) ** 2,
        # loads are linear in speed: speed where F/F_cr + (M/M_cr)^2 = 1 (EI_u), um/s
        "euler_EIu_speed_um_s": float(euler_load_scale(m["F_x"], m["M_x"], EI_UNWOUND, hook_length))
        * TYPICAL_SPEED
        * 1e6,
        "distance_per_flagellar_turn_um": {
            "ours": m["distance_per_flagellar_turn"] * 1e6,
            "paper": 0.113,
            "note": "measured for V. alginolyticus by Magariyama et al. 1995 (not in the paper); "
            "per lab-frame flagellar turn; the 1D Gray-Hancock model gives "
            f"{TYPICAL_SPEED / (m['rft_gh']['omega'] / (2 * np.pi)) * 1e6:.3f} um",
        },
        "F_ratio_to_1D": {
            "ours": f_ratio,
            "paper": 1.3,
            "note": f"{note_speed}; 1D model with Gray-Hancock coefficients (Lighthill gives "
            "the same F_x: the 1D hook force is the body drag)",
        },
        "M_ratio_to_1D": {
            "ours": m_ratio,
            "paper": 2.4,
            "note": f"{note_speed}; Gray-Hancock 1D model (Lighthill: "
            f"{m['M_x'] / m['rft_lighthill']['M_x']:.2f})",
        },
    }
