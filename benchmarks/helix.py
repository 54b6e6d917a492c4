"""Rigid-helix hydrodynamics: regularization study, model comparison, swimmer propulsion.

Run (each stage appends its raw numbers to benchmarks/results_helix.json, keyed by case, so a
stage can be rerun or extended without recomputing the others):

    python benchmarks/helix.py study      # surface tube vs points per ring, three eps rules
    python benchmarks/helix.py pitch      # pitch table: tube, SBT, 1D model (GH, Lighthill)
    python benchmarks/helix.py swimmer    # distance per flagellar turn, Table I swimmer
    python benchmarks/helix.py report     # tables (markdown) and the figure from the json

Untapered left-handed helix along +x (helix radius R, pitch P, axial length X, filament
radius a). Coefficients A11 = F_x/U_x (mu R), A12 = F_x/Omega_x (mu R^2), A22 = T_x/Omega_x
(mu R^3), F, T on the fluid (the `jaxflick.stokes` convention).

* Surface tube: `mesh` tube points (rings of `n_per_ring`, ring spacing = point spacing on a
  ring, alternate rings staggered) with regularized Stokeslets; eps = ratio x spacing or
  eps = c x a; the full 6 x 6 about the centre. Float64 LU up to `DENSE_MAX` points, above
  it `stokes.solve(method="refined")` (float32 Cholesky in place + float64 refinement).
* Centreline coupling: `rod.CentrelineCoupling` (Stokeslet + rotlet + dipole at the nodes).
* SBT: `sbt.resistance` with `sbt.cylinder_radius`.
* 1D model: `rft.helix_resistance`.
"""

from __future__ import annotations

import argparse
import resource
import time

import jax
import jax.numpy as jnp
import numpy as np
from _helix_common import (  # noqa: I001  (a script's sibling module)
    DENSE_MAX,
    ISSUE,
    MU,
    PITCHES,
    RH,
    SENSITIVITY,
    STUDY_FAMILIES,
    STUDY_NPR,
    helix,
    helix_curve,
    load,
    nondim6,
    save,
)

import jaxflick  # noqa: F401  (float64)
from jaxflick import params, rft, sbt, stokes
from jaxflick import rod as rodmod
from jaxflick.mesh import _tube  # tube points around an arbitrary centreline


def tube(pitch, axial, a, npr):
    _, _, length = helix(pitch, axial, 2)
    n_rings = int(np.ceil(length / (2 * np.pi * a / npr))) + 1
    c, t, _ = helix(pitch, axial, n_rings)
    pts = _tube(jnp.asarray(c), jnp.asarray(t), a, npr)
    return pts, max(length / (n_rings - 1), 2 * np.pi * a / npr)


def axial_coefficients(r6):
    return dict(
        A11=float(r6[0, 0] / (MU * RH)),
        A12=float(0.5 * (r6[0, 3] + r6[3, 0]) / (MU * RH**2)),
        A22=float(r6[3, 3] / (MU * RH**3)),
    )


def tube_coefficients(pitch, axial, a, npr, *, ratio=None, c=None, rtol=1e-12):
    """Tube 6 x 6 about the centre: float64 LU up to DENSE_MAX points, "refined" above."""
    pts, h = tube(pitch, axial, a, npr)
    eps = ratio * h if ratio is not None else c * a
    n = pts.shape[0]
    k = stokes.rigid_modes(pts, jnp.array([axial / 2, 0.0, 0.0]))
    method = "dense" if n <= DENSE_MAX else "refined"
    t0 = time.perf_counter()
    f, info = stokes.solve(pts, eps, MU * k, method=method, rtol=rtol, return_info=True)
    r6 = np.asarray(k.T @ f)
    dt = time.perf_counter() - t0
    r6n = nondim6(r6)
    out = axial_coefficients(r6)
    out.update(
        asym12=float(abs(r6[0, 3] - r6[3, 0]) / abs(r6[0, 3])),
        asym6=float(np.linalg.norm(r6n - r6n.T) / np.linalg.norm(r6n)),
        R6=r6n.tolist(),
        n_points=int(n),
        spacing_over_a=float(h / a),
        eps_over_a=float(eps / a),
        method=method,
        seconds=dt,
        peak_rss_gb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6,
    )
    keys = ("factorization", "blas_threads", "iterations", "residual", "assembly_s")
    for key in keys + ("factorization_s", "refinement_s"):
        if key in info:
            out[key] = info[key]
    return out


def centreline_coefficients(pitch, axial, a, n_seg, eps_over_a, spread=False):
    """Rigid-helix coefficients of the centreline coupling: one blob per node, or (`spread`)
    each node's load spread over its arclength share (`rod.centreline_coupling`'s
    quadrature)."""
    x, _, length = helix(pitch, axial, n_seg + 1)
    if spread:
        ds = np.full(n_seg, length / n_seg)
        counts = rodmod.quadrature_counts(ds, eps_over_a * a)
        cp = rodmod.CentrelineCoupling(
            viscosity=MU, eps=eps_over_a * a, ds=jnp.asarray(ds), n_sub=counts
        )
    else:
        cp = rodmod.CentrelineCoupling(viscosity=MU, eps=eps_over_a * a)
    q = jnp.tile(jnp.array([1.0, 0, 0, 0]), (n_seg + 1, 1))
    r6 = rodmod.rigid_resistance(cp, jnp.asarray(x), q, jnp.array([axial / 2, 0.0, 0.0]))
    return axial_coefficients(np.asarray(r6))


def sbt_coefficients(pitch, axial, a, n=48, n_quad=None, full=False):
    curve, length = helix_curve(pitch, axial)
    r6 = sbt.resistance(
        curve,
        sbt.cylinder_radius(a, length),
        MU,
        length=length,
        n=n,
        n_quad=n_quad,
        about=jnp.array([axial / 2, 0.0, 0.0]),
    )
    out = axial_coefficients(np.asarray(r6))
    if full:
        out["R6"] = nondim6(np.asarray(r6)).tolist()
    return out


def rft_coefficients(pitch, axial, a, coefficients):
    _, _, length = helix(pitch, axial, 2)
    fl = params.Flagellum(pitch=pitch, helix_radius=RH, filament_radius=a, length=length)
    h = rft.helix_resistance(fl, params.Fluid(viscosity=MU), coefficients)
    return dict(
        A11=float(h.A / (MU * RH)), A12=float(h.B / (MU * RH**2)), A22=float(h.D / (MU * RH**3))
    )


# ----------------------------------------------------------------------------- stages
def stage_study(nprs, families):
    g = ISSUE
    for fam in families:
        for npr in nprs:
            key = f"study/{fam}/{npr}"
            if "R6" in load().get(key, {}):
                continue
            kind, val = fam.split("=")
            kw = {"ratio": float(val)} if kind == "ratio" else {"c": float(val)}
            print(f"{key}: {tube(g['pitch'], g['axial'], g['a'], npr)[0].shape[0]} points ...")
            res = tube_coefficients(g["pitch"], g["axial"], g["a"], npr, **kw)
            print(key, {k: v for k, v in res.items() if k != "R6"}, flush=True)
            save(key, res)
    for n_seg in (22, 44, 88, 176, 352, 704):
        for e in (1.65, 3.0):
            key = f"centreline/eps={e}/{n_seg}"
            if key not in load():
                res = centreline_coefficients(g["pitch"], g["axial"], g["a"], n_seg, e)
                print(key, res, flush=True)
                save(key, res)
    stage_centreline_spread(g)


def stage_centreline_spread(g=ISSUE):
    """The package's coupling (`rod.centreline_coupling`: loads spread per node) vs segments."""
    for n_seg in (10, 20, 30, 60, 120):
        for e in (1.65, 3.0):
            key = f"centreline_spread/eps={e}/{n_seg}"
            if key not in load():
                res = centreline_coefficients(g["pitch"], g["axial"], g["a"], n_seg, e, True)
                print(key, res, flush=True)
                save(key, res)
    for n in (8, 16, 32, 64):
        key = f"sbt_conv/{n}"
        if "R6" not in load().get(key, {}):
            t0 = time.perf_counter()
            res = sbt_coefficients(g["pitch"], g["axial"], g["a"], n=n, full=True)
            res["seconds"] = time.perf_counter() - t0
            print(key, res, flush=True)
            save(key, res)


def stage_pitch(ratio=0.35, nprs=(5, 6, 7), pitches=PITCHES):
    a, axial = 0.063 * RH, 20.0 * RH
    for p in pitches:
        pitch = p * RH
        for npr in nprs:
            key = f"pitch/{p}/tube/ratio={ratio}/{npr}"
            if key in load():
                continue
            res = tube_coefficients(pitch, axial, a, npr, ratio=ratio)
            print(key, res, flush=True)
            save(key, res)
        for name, fn in [
            ("sbt", lambda: sbt_coefficients(pitch, axial, a, n=32)),
            ("gray-hancock", lambda: rft_coefficients(pitch, axial, a, "gray-hancock")),
            ("lighthill", lambda: rft_coefficients(pitch, axial, a, "lighthill")),
        ]:
            key = f"pitch/{p}/{name}"
            if key not in load():
                save(key, fn())


def _free(rb, rf):
    """Force- and torque-free swimmer from body and flagellum 6 x 6 (about the origin) without
    interaction: (Rb + Rf) V + Rf[:, 3] omega = 0; distance per flagellar turn."""
    v = -np.linalg.solve(rb + rf, rf[:, 3])
    return float(-v[0] * 2 * np.pi / (1 + v[3]))


def _untapered_swimmer_parts(fl, eps_ratio, npr=7):
    """Untapered Table I helix starting at (0, R, 0) (axis = body axis): tube points, eps and
    the SBT curve. The package's Higdon helix (`geometry`) is the tapered one."""
    pitch, R, a, length = (
        float(v) for v in (fl.pitch, fl.helix_radius, fl.filament_radius, fl.length)
    )
    k = 2 * np.pi / pitch
    c = 1 / np.sqrt(1 + (k * R) ** 2)
    n_rings = int(np.ceil(length / (2 * np.pi * a / npr))) + 1
    s = np.linspace(0.0, length, n_rings)
    x = s * c
    cen = np.stack([x, R * np.cos(k * x), -R * np.sin(k * x)], 1)
    tan = np.stack([np.full_like(x, c), -R * k * c * np.sin(k * x), -R * k * c * np.cos(k * x)], 1)
    pts = _tube(jnp.asarray(cen), jnp.asarray(tan), a, npr)
    h = max(length / (n_rings - 1), 2 * np.pi * a / npr)

    def curve(q):
        xx = q * c
        return jnp.stack([xx, R * jnp.cos(k * xx), -R * jnp.sin(k * xx)])

    return pts, jnp.full((pts.shape[0],), eps_ratio * h), curve, length


def stage_swimmer(body_ratio=stokes.BODY_EPS_RATIO, flagellum_ratio=stokes.FLAGELLUM_EPS_RATIO):
    """Distance per flagellar turn from each model; Stokeslet eps = ratio x spacing per surface
    (the package defaults; the 2026-12-16 rows used 0.35 on both, key ratio=0.35)."""
    from jaxflick.stokes._swimmer import _swimmer_unit  # custom (untapered) flagellum points

    body, fluid = params.CellBody(), params.Fluid()
    mu = float(fluid.viscosity)
    gap = jaxflick.mesh.DEFAULT_GAP
    rb = np.asarray(stokes.spheroid_resistance(body, fluid, gap=gap))
    rb_s = np.asarray(stokes.body_resistance(body, fluid, gap=gap, eps_ratio=body_ratio))
    zeta = float(stokes.spheroid_coefficients(body.a, body.b, fluid.viscosity)[0])
    fl = params.Flagellum()
    for label in ("tapered", "untapered"):
        key = f"swimmer/{label}/body={body_ratio},flagellum={flagellum_ratio}"
        if key in load():
            continue
        out = {}
        t0 = time.perf_counter()
        if label == "tapered":
            full = stokes.free_swimmer(
                body, fl, fluid, body_eps_ratio=body_ratio, flagellum_eps_ratio=flagellum_ratio
            )
            out["stokeslet_full"] = float(full.distance_per_flagellar_turn)
            rf_s = np.asarray(stokes.flagellum_resistance(fl, fluid, eps_ratio=flagellum_ratio))
            rf_sbt = np.asarray(sbt.flagellum_resistance(fl, fluid))
            for c in ("gray-hancock", "lighthill"):
                rr = np.asarray(rft.centreline_resistance(fl, fluid, c, spin_drag=True))
                out[f"rft_{c}_6x6"] = _free(rb, rr)
        else:
            fp, fe, curve, length = _untapered_swimmer_parts(fl, flagellum_ratio)
            bp, be = stokes.body_points(body, eps_ratio=body_ratio, gap=gap)
            unit = _swimmer_unit(bp, be, fp, fe, fluid.viscosity, "dense")
            v = np.asarray(unit["velocity"])
            w = np.asarray(unit["angular_velocity"])
            out["stokeslet_full"] = float(-v[0] * 2 * np.pi / (1 + w[0]))
            rf_s = np.asarray(stokes.resistance(fp, fe, mu))
            rf_sbt = np.asarray(sbt.resistance(curve, fl.filament_radius, mu, length=length))
        out["stokeslet_no_interaction"] = _free(rb_s, rf_s)
        out["exact_body_stokeslet_flagellum"] = _free(rb, rf_s)
        out["sbt"] = _free(rb, rf_sbt)
        for c in ("gray-hancock", "lighthill"):
            h = rft.helix_resistance(fl, fluid, c)
            out[f"rft_{c}_1d"] = float(2 * np.pi * h.B / (h.A + zeta))
        out["seconds"] = time.perf_counter() - t0
        print(key, out, flush=True)
        save(key, out)


def stage_body(ratios=(0.35, 0.44, 0.5), ns=(800, 1600)):
    """Table I spheroid body (and a sphere) from surface Stokeslets vs the closed forms, for the
    eps ratios of the study: relative errors of the diagonal about the body centre."""
    body, fluid = params.CellBody(), params.Fluid()
    exact = np.diag(np.asarray(stokes.spheroid_resistance(body, fluid, about="center")))
    for r in ratios:
        for n in ns:
            key = f"body/ratio={r}/{n}"
            if key in load():
                continue
            rb = np.asarray(
                stokes.body_resistance(body, fluid, n=n, eps_ratio=r, gap=0.0, cache=False)
            )
            rc = np.asarray(
                stokes.shift_resistance(rb, np.zeros(3), np.array([-float(body.a), 0, 0]))
            )
            save(key, {"rel_err_diag": list(np.diag(rc) / exact - 1)})
    sph = np.asarray(stokes.sphere_resistance(1e-6, MU))
    for r in ratios:
        key = f"body/sphere/ratio={r}/800"
        if key not in load():
            pts, _, h = jaxflick.mesh.ellipsoid(1e-6, 1e-6, 800)
            rr = np.asarray(stokes.resistance(pts, r * h, MU))
            save(key, {"rel_err_diag": list(np.diag(rr) / np.diag(sph) - 1)})


def stage_sensitivity():
    """Distance per flagellar turn (SBT flagellum + exact body, no interaction) when one
    Table I geometric input changes."""
    fluid = params.Fluid()
    for name, kw, bk in SENSITIVITY:
        key = f"sensitivity/{name}"
        if key in load():
            continue
        body, fl = params.CellBody(**bk), params.Flagellum(**kw)
        rb = np.asarray(stokes.spheroid_resistance(body, fluid, gap=jaxflick.mesh.DEFAULT_GAP))
        save(key, {"sbt": _free(rb, np.asarray(sbt.flagellum_resistance(fl, fluid)))})


def stage_downstream(cases=((0.35, 0.35), (0.35, 0.44))):
    """Loads at 70 um/s (full interaction) and k_H* (rigid swimmer, Eq 7) at the default
    resolution for (body eps ratio, flagellum eps ratio); the 1D model beside them."""
    from jaxflick import stability, swim
    from jaxflick.stokes._swimmer import _swimmer_unit  # one eps ratio per surface

    body, fl, fluid = params.CellBody(), params.Flagellum(), params.Fluid()
    speed = 70e-6
    for rb, rf in cases:
        key = f"downstream/body={rb},flagellum={rf}"
        if key in load():
            continue
        t0 = time.perf_counter()
        bp, be = stokes.body_points(body, eps_ratio=rb)
        fp, fe = stokes.flagellum_points(fl, eps_ratio=rf)
        unit = _swimmer_unit(bp, be, fp, fe, fluid.viscosity, "dense")
        omega = speed / float(-unit["velocity"][0])
        sw = swim.Swimmer.from_params(
            body, fl, fluid, body_kwargs={"eps_ratio": rb}, flagellum_kwargs={"eps_ratio": rf}
        )
        kh = float(stability.critical_kh(sw).k_h)
        out = dict(
            F_x_pN=float(unit["hook_force"][0]) * omega * 1e12,
            M_x_pNnm=float(unit["hook_torque"][0]) * omega * 1e21,
            omega_Hz=omega / (2 * np.pi),
            k_h_star=kh,
            seconds=time.perf_counter() - t0,
        )
        print(key, out, flush=True)
        save(key, out)
    key = "downstream/1d-gray-hancock"
    if key not in load():
        ld = rft.loads_at_speed(body, fl, fluid, speed)
        save(
            key,
            dict(
                F_x_pN=float(ld.F_x) * 1e12,
                M_x_pNnm=float(ld.M_x) * 1e21,
                omega_Hz=float(ld.omega) / (2 * np.pi),
                k_h_star=float("nan"),
                seconds=0.0,
            ),
        )


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument(
        "stage",
        choices=[
            "study",
            "centreline",
            "pitch",
            "swimmer",
            "downstream",
            "sensitivity",
            "body",
            "report",
        ],
    )
    ap.add_argument("--npr", type=int, nargs="*", default=list(STUDY_NPR))
    ap.add_argument("--families", nargs="*", default=list(STUDY_FAMILIES))
    ap.add_argument("--pitch-ratio", type=float, default=None)
    ap.add_argument("--pitches", type=int, nargs="*", default=list(PITCHES))
    args = ap.parse_args()
    if args.stage == "study":
        stage_study(args.npr, args.families)
    elif args.stage == "centreline":
        stage_centreline_spread()
    elif args.stage == "pitch":
        if args.pitch_ratio is None:
            stage_pitch()
        else:  # a check of another eps ratio at chosen pitches / resolutions
            stage_pitch(args.pitch_ratio, tuple(args.npr), tuple(args.pitches))
    elif args.stage == "swimmer":
        stage_swimmer()
    elif args.stage == "downstream":
        stage_downstream()
    elif args.stage == "sensitivity":
        stage_sensitivity()
    elif args.stage == "body":
        stage_body()
    elif args.stage == "report":
        from _helix_report import report

        report()


if __name__ == "__main__":
    jax.config.update("jax_enable_x64", True)
    main()
