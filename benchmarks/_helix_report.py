"""Tables and the figure of benchmarks/helix.py, from its results_helix.json (`python
benchmarks/helix.py report`): Richardson limits in the spacing, the regularization study, the
pitch table, the swimmer's propulsion."""

import os

import numpy as np
from _helix_common import (  # noqa: I001  (a script's sibling module)
    HERE,
    ISSUE,
    PITCHES,
    SENSITIVITY,
    SYM_ZERO,
    helix,
    load,
    symmetry_frame,
)


def _family(data, prefix):
    rows = sorted(
        (int(k.rsplit("/", 1)[1]), v) for k, v in data.items() if k.startswith(prefix + "/")
    )
    return rows


COEF = ("A11", "A12", "A22")
# Richardson in the spacing h for the study families: the main triple of resolutions (points
# per ring) and the triples whose extrapolations, compared with the main one, give the
# uncertainty. h = 2 pi a / n here, so n = 12, 14, 16 are nearly evenly spaced in h.
MAIN_TRIPLE = (12, 14, 16)
ALT_TRIPLES = ((10, 12, 14), (14, 15, 16), (11, 13, 15), (12, 13, 14))
REF_FAMILIES = ("ratio=0.35", "ratio=0.44")


def observed_order(hs, ys):
    """Observed order p from three resolutions h1 > h2 > h3 (ys scalars or arrays): the root of
    (y1 - y2).(y2 - y3) / |y2 - y3|^2 = (h1^p - h2^p) / (h2^p - h3^p) in [0.1, 8] (bisection;
    the right side increases with p); nan when the differences change sign or p is outside."""
    h1, h2, h3 = (float(h) for h in hs)
    y1, y2, y3 = (np.ravel(np.asarray(y, float)) for y in ys)
    d12, d23 = y1 - y2, y2 - y3
    if not np.any(d23):
        return float("nan")
    rho = float(d12 @ d23 / (d23 @ d23))

    def g(p):
        return (h1**p - h2**p) / (h2**p - h3**p) - rho

    lo, hi = 0.1, 8.0
    if rho <= 0 or g(lo) > 0 or g(hi) < 0:
        return float("nan")
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if g(mid) < 0 else (lo, mid)
    return 0.5 * (lo + hi)


def extrapolate(h2, h3, y2, y3, p):
    """Limit h -> 0 from the two finest (h2 > h3) with y = y0 + C h^p."""
    return np.asarray(y3, float) + (np.asarray(y3, float) - y2) / ((h2 / h3) ** p - 1)


def _quantities(v):
    """A11, A12, A22 and the 6 x 6 (nondimensional, symmetry frame) of one study entry."""
    r6 = symmetry_frame(np.asarray(v["R6"]), ISSUE["pitch"], ISSUE["axial"])
    return np.array([v[c] for c in COEF]), r6


def _weights(r6):
    """Weights 1 / sqrt(R_ii R_jj) of the 6 x 6 entries not zero by symmetry, 0 on the others
    (the family's order is observed on the diagonally scaled matrix)."""
    dg = np.sqrt(np.abs(np.diag(r6)))
    return np.where(SYM_ZERO, 0.0, 1.0 / np.outer(dg, dg))


def family_limit(rows):
    """Richardson limit of one family (rows: [(n per ring, entry)] with 'R6').

    The order p is observed from the 6 x 6 entries not zero by symmetry (scaled by
    1 / sqrt(R_ii R_jj)) of MAIN_TRIPLE; every quantity is extrapolated from the triple's two
    finest with that p.
    Uncertainty per quantity: the largest difference from the same procedure on ALT_TRIPLES.
    Returns dict(p, p_coef (A11, A12, A22 each), coef, coef_unc, r6, r6_unc, triples) or None.
    """
    by = {n: v for n, v in rows if "R6" in v}

    def one(triple):
        if not all(n in by for n in triple):
            return None
        hs = [by[n]["spacing_over_a"] for n in triple]
        qs = [_quantities(by[n]) for n in triple]
        w = _weights(qs[-1][1])
        p = observed_order(hs, [q[1] * w for q in qs])
        if not np.isfinite(p):
            return None
        coef = extrapolate(hs[1], hs[2], qs[1][0], qs[2][0], p)
        r6 = extrapolate(hs[1], hs[2], qs[1][1], qs[2][1], p)
        pc = [observed_order(hs, [q[0][i] for q in qs]) for i in range(3)]
        return dict(p=p, p_coef=pc, coef=coef, r6=r6)

    main = one(MAIN_TRIPLE)
    if main is None:
        return None
    alts = [(t, one(t)) for t in ALT_TRIPLES]
    alts = [(t, a) for t, a in alts if a is not None]
    main["coef_unc"] = np.max([np.abs(a["coef"] - main["coef"]) for _, a in alts], axis=0)
    main["r6_unc"] = np.max([np.abs(a["r6"] - main["r6"]) for _, a in alts], axis=0)
    main["alt_p"] = {t: a["p"] for t, a in alts}
    hs = [by[n]["spacing_over_a"] for n in MAIN_TRIPLE[1:]]
    c2, c3 = (_quantities(by[n])[0] for n in MAIN_TRIPLE[1:])
    main["coef_p1"] = extrapolate(hs[0], hs[1], c2, c3, 1.0)
    return main


def r6_errors(r6, ref):
    """Errors of a 6 x 6 against a reference, both in the symmetry frame: (largest relative
    entry error over the entries not zero by symmetry, relative Frobenius error, largest
    entry error scaled by sqrt(ref_ii ref_jj), index of the first, index of the third)."""
    m = ~SYM_ZERO
    d = np.abs(np.asarray(r6) - ref)
    rel = np.where(m, d / np.abs(ref), 0.0)
    dg = np.sqrt(np.abs(np.diag(ref)))
    scaled = d / np.outer(dg, dg)
    i = np.unravel_index(np.argmax(rel), rel.shape)
    k = np.unravel_index(np.argmax(scaled), scaled.shape)
    fro = float(np.linalg.norm(np.asarray(r6) - ref) / np.linalg.norm(ref))
    return float(rel[i]), fro, float(scaled[k]), i, k


_AXES = ("x", "n", "b")  # b = x cross n
_LABELS = [f"{k}{ax}" for k in ("U", "W") for ax in _AXES]
_ROWS = [f"{k}{ax}" for k in ("F", "T") for ax in _AXES]


def _solver(v):
    if v.get("method") == "refined":
        # one OpenBLAS thread for matrices over 2^31 bytes (stokes._assembly; entries of the
        # 2026-12-21 run predate the "blas_threads" key)
        one = v.get("blas_threads", 1 if 4 * (3 * v["n_points"]) ** 2 >= 2**31 else None) == 1
        th = ", 1 thread" if one else ""
        it = v.get("iterations", "?")
        return f"f32 {v.get('factorization', '?')} + {it} refinement step(s){th}"
    return "f64 LU (dense)"


def study_text(data):
    out = []
    fams = sorted({k.split("/")[1] for k in data if k.startswith("study/")})
    lims = {f: family_limit(_family(data, f"study/{f}")) for f in fams}
    ref = None
    refs = [lims[f] for f in REF_FAMILIES if lims.get(f) is not None]
    if len(refs) == 2:
        # Both families estimate the same continuum limit: their mean, uncertain by the larger
        # of half their difference and the smaller of their own uncertainties.
        a, b = refs
        ref = {q: 0.5 * (a[q] + b[q]) for q in ("coef", "r6")} | {
            q + "_unc": np.maximum(
                0.5 * np.abs(a[q] - b[q]), np.minimum(a[q + "_unc"], b[q + "_unc"])
            )
            for q in ("coef", "r6")
        }
    out.append("### Surface tube vs resolution (a = 0.063 R, axial length 20.6 R, pitch 9.81 R)\n")
    out.append(
        "A11, A12, A22 in mu R, mu R^2, mu R^3; 6x6 error: relative Frobenius error of the "
        "whole nondimensional 6 x 6 against the family's own Richardson limit. Solver: float64 "
        "LU up to DENSE_MAX = 4200 points, float32 Cholesky in place + float64 iterative "
        'refinement to a relative residual of 1e-12 above (`stokes.solve(method="refined")`).'
        " Peak: the process's peak resident memory (one resolution per process).\n"
    )
    out.append(
        "| eps rule | points/ring | points | spacing/a | eps/a | A11 | A12 | A22 | 6x6 err "
        "| solver | solve (s) | peak (GB) |"
    )
    out.append("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for fam in fams:
        rows = _family(data, f"study/{fam}")
        lim = lims[fam]
        for npr, v in rows:
            if "R6" in v and lim is not None:
                err6 = f"{100 * r6_errors(_quantities(v)[1], lim['r6'])[1]:.3f}%"
            else:
                err6 = ""
            solver = _solver(v) if "R6" in v else "f64 LU (2026-12-16 run)"
            peak = f"{v['peak_rss_gb']:.1f}" if "peak_rss_gb" in v else ""
            out.append(
                f"| {fam} | {npr} | {v['n_points']} | {v['spacing_over_a']:.3f} | "
                f"{v['eps_over_a']:.3f} | {v['A11']:.4f} | {v['A12']:.4f} | {v['A22']:.4f} | "
                f"{err6} | {solver} | {v['seconds']:.0f} | {peak} |"
            )
        if lim is not None:
            cells = " | ".join(
                f"**{lim['coef'][i]:.4f}** +- {lim['coef_unc'][i]:.4f}" for i in range(3)
            )
            out.append(f"| {fam} | h -> 0 (p = {lim['p']:.2f}) | | 0 | | {cells} | | | | |")
    out.append(
        f"\n**Richardson extrapolation.** Observed order p from the three finest even "
        f"resolutions {MAIN_TRIPLE} per ring (h ratios 1.17, 1.14; the three finest of all, "
        "14, 15, 16, have ratios 1.07 and amplify the resolution-to-resolution jitter of the "
        "ring count, so they are one of the checks): the root of (y1 - y2)/(y2 - y3) = "
        "(h1^p - h2^p) / (h2^p - h3^p), for the family from the 20 entries of the 6 x 6 that "
        "are not zero by symmetry (scaled by 1 / sqrt(R_ii R_jj), projected), and for each axial "
        "coefficient alone. Every 6 x 6 entry and A11, A12, A22 is extrapolated with the "
        "family's p from the two finest (y0 = y3 + (y3 - y2) / ((h2/h3)^p - 1)); the "
        "uncertainty is the largest difference from the same procedure on the triples "
        + ", ".join(str(t) for t in ALT_TRIPLES)
        + " (where run); the last column extrapolates the two finest with p = 1 instead (the "
        "order of the O(eps) regularization error when eps is tied to h). The common reference "
        "is the mean of the ratio=0.35 and ratio=0.44 limits, uncertain by the larger of half "
        "their difference and the smaller of their uncertainties. The 6 x 6 is taken about the "
        "tube's centre in the frame (x, n, b): x the helix axis, n the two-fold axis (through "
        "the centre, towards the centreline's midpoint), b = x cross n; a rotation by pi about "
        "n maps the helix onto itself, so 16 entries (F_x/U_n, F_n/U_b, ... in each 3 x 3 "
        "block) vanish for the continuous helix.\n"
    )
    out.append(
        "| eps rule | p (6x6) | p (A11 / A12 / A22 alone) | p of the other triples | A11 | A12 "
        "| A22 | with p = 1: A11 / A12 / A22 |"
    )
    out.append("|---|---|---|---|---|---|---|---|")

    def fp(x):
        return f"{x:.2f}" if np.isfinite(x) else "n/a"

    for fam in fams:
        lim = lims[fam]
        if lim is None:
            continue
        alt = ", ".join(f"{fp(p)} {t}" for t, p in lim["alt_p"].items())
        cells = " | ".join(f"{lim['coef'][i]:.4f} +- {lim['coef_unc'][i]:.4f}" for i in range(3))
        p1 = " / ".join(f"{x:.4f}" for x in lim["coef_p1"])
        out.append(
            f"| {fam} | {fp(lim['p'])} | {' / '.join(fp(x) for x in lim['p_coef'])} | {alt} | "
            f"{cells} | {p1} |"
        )
    if ref is not None:
        cells = " | ".join(f"{ref['coef'][i]:.4f} +- {ref['coef_unc'][i]:.4f}" for i in range(3))
        out.append(f"| common reference (mean of {' and '.join(REF_FAMILIES)}) | | | | {cells} | |")
        a, b = (lims[f] for f in REF_FAMILIES)
        d = " / ".join(f"{100 * (a['coef'][i] / b['coef'][i] - 1):+.2f}%" for i in range(3))
        e6 = r6_errors(a["r6"], b["r6"])
        out.append(
            f"\n{REF_FAMILIES[0]} limit vs {REF_FAMILIES[1]} limit: A11 / A12 / A22 {d}; 6 x 6 "
            f"largest relative entry difference {100 * e6[0]:.2f}% ({_ROWS[e6[3][0]]}/"
            f"{_LABELS[e6[3][1]]}), scaled by sqrt(Rii Rjj) {100 * e6[2]:.3f}%, Frobenius "
            f"{100 * e6[1]:.3f}%.\n"
        )
    out.append(
        "\nError at the default resolution (7 points per ring): against the family's own limit "
        "and against the common reference limit. 6x6 max: the largest relative error over the "
        "20 entries not zero by symmetry; 6x6 F: relative Frobenius error of the whole matrix.\n"
    )
    out.append(
        "| eps rule | vs | A11 | A12 | A22 | 6x6 max (entry) | 6x6 max / sqrt(Rii Rjj) (entry) "
        "| 6x6 F | A11, A12, A22 within 2%? |"
    )
    out.append("|---|---|---|---|---|---|---|---|---|")
    for fam in fams:
        v = dict(_family(data, f"study/{fam}")).get(7)
        if v is None or "R6" not in v:
            continue
        coef, r6 = _quantities(v)
        for lab, L in (("own limit", lims[fam]), ("reference", ref)):
            if L is None:
                continue
            errs = coef / L["coef"] - 1
            ent, fro, sc, (i, j), (k, m) = r6_errors(r6, L["r6"])
            ok = "yes" if np.max(np.abs(errs)) < 0.02 else "no"
            out.append(
                f"| {fam} | {lab} | "
                + " | ".join(f"{100 * e:+.2f}%" for e in errs)
                + f" | {100 * ent:.1f}% ({_ROWS[i]}/{_LABELS[j]}) | {100 * sc:.2f}% "
                f"({_ROWS[k]}/{_LABELS[m]}) | {100 * fro:.2f}% | {ok} |"
            )
    if ref is not None:
        out.append(
            "\nCommon reference limit of the 6 x 6 (symmetry frame, about the centre; force rows "
            "F, torque rows T, velocity columns U, rotation columns W; F/U in mu R, F/W and T/U "
            "in mu R^2, T/W in mu R^3; +- the uncertainty; entries zero by symmetry in "
            "brackets):\n"
        )
        out.append("| | " + " | ".join(_LABELS) + " |")
        out.append("|---|" + "---|" * 6)
        for i in range(6):
            cells = []
            for j in range(6):
                c = f"{ref['r6'][i, j]:.3f} +- {ref['r6_unc'][i, j]:.3f}"
                cells.append(f"[{c}]" if SYM_ZERO[i, j] else c)
            out.append(f"| {_ROWS[i]} | " + " | ".join(cells) + " |")
        sb = data.get("sbt_conv/64")
        if sb and "R6" in sb:
            r_sbt = symmetry_frame(np.asarray(sb["R6"]), ISSUE["pitch"], ISSUE["axial"])
            errs = [sb[c] / ref["coef"][i] - 1 for i, c in enumerate(COEF)]
            ent, fro, sc, (i, j), (k, m) = r6_errors(r_sbt, ref["r6"])
            out.append(
                "\nSlender-body theory (n = 64) against the common reference: "
                + ", ".join(f"{c} = {sb[c]:.3f} ({100 * e:+.2f}%)" for c, e in zip(COEF, errs))
                + f"; 6 x 6 largest relative entry difference {100 * ent:.1f}% ({_ROWS[i]}/"
                f"{_LABELS[j]}), largest scaled by sqrt(Rii Rjj) {100 * sc:.2f}% ({_ROWS[k]}/"
                f"{_LABELS[m]}), Frobenius {100 * fro:.2f}%. Against each family's limit: "
                + "; ".join(
                    f"{f}: "
                    + " / ".join(
                        f"{100 * (sb[c] / lims[f]['coef'][k] - 1):+.2f}%"
                        for k, c in enumerate(COEF)
                    )
                    for f in fams
                    if lims.get(f) is not None
                )
                + " (A11 / A12 / A22).\n"
            )
            dev = []
            for i in range(6):
                for j in range(i, 6):
                    if not SYM_ZERO[i, j]:
                        dev.append(
                            f"{_ROWS[i]}/{_LABELS[j]} {r_sbt[i, j]:.3f} "
                            f"({100 * (r_sbt[i, j] / ref['r6'][i, j] - 1):+.1f}%)"
                        )
            out.append(
                "SBT 6 x 6 entries (upper triangle, not zero by symmetry): "
                + ", ".join(dev)
                + ".\n"
            )
    return out, ref


def report_text():
    data = load()
    out, lim = study_text(data)
    if lim is not None:
        ref = {c: lim["coef"][i] for i, c in enumerate(COEF)}
        out.append("\n### Centreline coupling (rod.CentrelineCoupling) vs nodes\n")
        out.append(
            "Differences against the common reference limit of the tube. One blob per node "
            "(`rod.CentrelineCoupling`'s default n_sub = 1):\n"
        )
        out.append("| eps/a | nodes | ds/a | A11 | A12 | A22 | vs tube limit |")
        out.append("|---|---|---|---|---|---|---|")
        _, _, length = helix(ISSUE["pitch"], ISSUE["axial"], 2)
        for prefix, quad in (("centreline", "one blob per node"), ("centreline_spread", "")):
            if quad == "":
                out.append(
                    "\nEach node's load spread over its arclength share at ceil(ds / eps) "
                    "points (`rod.centreline_coupling`, the package's coupling for `flick` and "
                    "the Fig 4 stage, at eps = 1.65 a):\n"
                )
                out.append("| eps/a | nodes | ds/a | A11 | A12 | A22 | vs tube limit |")
                out.append("|---|---|---|---|---|---|---|")
            for e in ("1.65", "3.0"):
                for nseg, v in _family(data, f"{prefix}/eps={e}"):
                    d = " / ".join(f"{100 * (v[c] / ref[c] - 1):+.1f}%" for c in COEF)
                    out.append(
                        f"| {e} | {nseg + 1} | {length / nseg / ISSUE['a']:.2f} | "
                        f"{v['A11']:.3f} | {v['A12']:.3f} | {v['A22']:.3f} | {d} |"
                    )
    sbc = _family(data, "sbt_conv")
    if sbc:
        out.append("\n### Slender-body theory vs collocation nodes n (same helix)\n")
        out.append("| n | A11 | A12 | A22 |")
        out.append("|---|---|---|---|")
        for n, v in sbc:
            out.append(f"| {n} | {v['A11']:.9f} | {v['A12']:.9f} | {v['A22']:.9f} |")
    out.append(pitch_text(data))
    out.append(swimmer_text(data))
    return "\n".join(out)


PITCH_FAMILY = "ratio=0.44"  # the package's flagellar default; its error is O(h) (study)


def _linear_limit(rows, i, j):
    """p = 1 Richardson limit per coefficient from the rows i, j (finer last) of a family."""
    (_, a), (_, b) = rows[i], rows[j]
    ha, hb = a["spacing_over_a"], b["spacing_over_a"]
    return {c: b[c] + (b[c] - a[c]) * hb / (ha - hb) for c in COEF}


def pitch_text(data):
    out = ["\n### Helix table (axial length 20 R, a = 0.063 R, untapered)\n"]
    out.append(
        f"Tube: eps = 0.44 x spacing ({PITCH_FAMILY}, the package's flagellar default) at 7, 8 "
        "and 10 points per ring (float64 LU up to DENSE_MAX points, `stokes.solve(method="
        '"refined")` above); limit: Richardson with p = 1 (the order the study above observes '
        "for eps tied to the spacing) from 8 and 10 per ring, +- its difference from the same "
        "from 7 and 10. Differences relative to the tube limit; the last column is the "
        "package default's own error (7 per ring).\n"
    )
    out.append(
        "| P/R | coef | tube at 10/ring | tube limit | SBT | GH | Lighthill "
        "| SBT | GH | Lighthill | 7/ring |"
    )
    out.append("|---|---|---|---|---|---|---|---|---|---|---|")
    table = {}
    for p in PITCHES:
        rows = [r for r in _family(data, f"pitch/{p}/tube/{PITCH_FAMILY}") if r[0] in (7, 8, 10)]
        if [n for n, _ in rows] != [7, 8, 10] or f"pitch/{p}/sbt" not in data:
            continue
        lim, alt = _linear_limit(rows, 1, 2), _linear_limit(rows, 0, 2)
        for c in COEF:
            s, g, l_ = (data[f"pitch/{p}/{m}"][c] for m in ("sbt", "gray-hancock", "lighthill"))
            table[(p, c)] = (lim[c], s, g, l_)
            out.append(
                f"| {p} | {c} | {rows[2][1][c]:.2f} | {lim[c]:.2f} +- {abs(lim[c] - alt[c]):.2f} "
                f"| {s:.2f} | {g:.2f} | {l_:.2f} | {100 * (s / lim[c] - 1):+.1f}% | "
                f"{100 * (g / lim[c] - 1):+.1f}% | {100 * (l_ / lim[c] - 1):+.1f}% | "
                f"{100 * (rows[0][1][c] / lim[c] - 1):+.1f}% |"
            )
    _figure(table)
    return "\n".join(out)


def _figure(table):
    if not table:
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(11, 3.4))
    ps = sorted({p for p, _ in table})
    for ax, c in zip(axes, COEF):
        for k, (lab, mk) in enumerate(
            [
                ("Stokeslet tube (h -> 0)", "o-"),
                ("SBT", "s--"),
                ("RFT Gray-Hancock", "^:"),
                ("RFT Lighthill", "v:"),
            ]
        ):
            ax.plot(ps, [table[(p, c)][k] for p in ps], mk, label=lab, ms=4)
        ax.set_xlabel("pitch / R")
        ax.set_title(c + {"A11": " / (mu R)", "A12": " / (mu R^2)", "A22": " / (mu R^3)"}[c])
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    path = os.path.join(HERE, "..", "docs", "figures", "helix_pitch.png")
    fig.savefig(path, dpi=120)


def swimmer_text(data):
    rows = [(k, v) for k, v in sorted(data.items()) if k.startswith("swimmer/")]
    if not rows:
        return ""
    out = ["\n### Distance per flagellar turn, Table I swimmer (um; measured 0.113)\n"]
    labels = [
        (
            "stokeslet_full",
            "Stokeslets, body + flagellum with full interaction (`stokes.free_swimmer`)",
        ),
        ("stokeslet_no_interaction", "Stokeslets, body and flagellum without interaction"),
        (
            "exact_body_stokeslet_flagellum",
            "exact spheroid body + Stokeslet flagellum, no interaction",
        ),
        ("sbt", "exact spheroid body + slender-body flagellum, no interaction"),
        ("rft_gray-hancock_6x6", "exact body + local drag (Gray-Hancock) on the actual centreline"),
        ("rft_lighthill_6x6", "exact body + local drag (Lighthill) on the actual centreline"),
        ("rft_gray-hancock_1d", "1D model (Gray-Hancock), untapered by construction"),
        ("rft_lighthill_1d", "1D model (Lighthill), untapered by construction"),
    ]
    heads = [k.split("/")[1] + " " + k.split("/")[2] for k, _ in rows]
    out.append("| model | " + " | ".join(heads) + " |")
    out.append("|---|" + "---|" * len(rows))
    for key, lab in labels:
        cells = [f"{1e6 * v[key]:.4f}" if key in v else "n/a" for _, v in rows]
        out.append(f"| {lab} | " + " | ".join(cells) + " |")
    bod = sorted((k, v) for k, v in data.items() if k.startswith("body/"))
    if bod:
        out.append("\n### Body: surface Stokeslets vs closed forms (relative error, diagonal)\n")
        out.append("| case | F_x | F_y | F_z | T_x | T_y | T_z |")
        out.append("|---|---|---|---|---|---|---|")
        for k, v in bod:
            cells = " | ".join(f"{100 * e:+.2f}%" for e in v["rel_err_diag"])
            out.append(f"| {k.split('/', 1)[1]} | {cells} |")
    sens = [(k.split("/", 1)[1], v["sbt"]) for k, v in data.items() if k.startswith("sensitivity/")]
    if sens:
        out.append("\n### Sensitivity (SBT flagellum + exact body): distance per flagellar turn\n")
        out.append("| geometry | um per turn |")
        out.append("|---|---|")
        for name, _, _ in SENSITIVITY:
            val = dict(sens).get(name)
            if val is not None:
                out.append(f"| {name} | {1e6 * val:.4f} |")
    dn = [(k, v) for k, v in sorted(data.items()) if k.startswith("downstream/")]
    if dn:
        out.append("\n### Downstream: loads at 70 um/s and k_H* (Table I, default resolution)\n")
        out.append(
            "| eps rule | F_x (pN) | M_x (pN nm) | rotation rate (Hz; Stokeslet: flagellum "
            "relative to the body, 1D: lab frame) | k_H* |"
        )
        out.append("|---|---|---|---|---|")
        for k, v in dn:
            out.append(
                f"| {k.split('/')[1]} | {v['F_x_pN']:.3f} | {v['M_x_pNnm']:.1f} | "
                f"{v['omega_Hz']:.1f} | {v['k_h_star']:.4f} |"
            )
    return "\n".join(out)


def report():
    """Markdown tables (printed) and the pitch figure from the json."""
    print(report_text())
