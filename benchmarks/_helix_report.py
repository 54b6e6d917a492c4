"""Tables and the figure of benchmarks/helix.py, from its results_helix.json (`python
benchmarks/helix.py report`): Richardson limits in the spacing, the regularization study, the
pitch table, the swimmer's propulsion."""

import os

import numpy as np
from _helix_common import HERE, ISSUE, PITCHES, SENSITIVITY, helix, load


def richardson(hs, vals):
    """Continuum limit of values at spacings hs: least-squares A + B h (+ C h^2 with 3 or more
    points). Returns (limit, spread): spread = |quadratic - linear| limit (0 if < 3 points)."""
    hs, vals = np.asarray(hs, float), np.asarray(vals, float)
    lin = np.polyfit(hs, vals, 1)[-1] if len(hs) >= 2 else vals[-1]
    if len(hs) < 3:
        return float(lin), float("nan")
    quad = np.polyfit(hs, vals, 2)[-1]
    return float(quad), float(abs(quad - lin))


def _family(data, prefix):
    rows = sorted(
        (int(k.rsplit("/", 1)[1]), v) for k, v in data.items() if k.startswith(prefix + "/")
    )
    return rows


COEF = ("A11", "A12", "A22")


def report_text():
    data = load()
    out = []
    fams = sorted({k.split("/")[1] for k in data if k.startswith("study/")})
    limits = {}
    out.append("### Surface tube vs resolution (a = 0.063 R, axial length 20.6 R, pitch 9.81 R)\n")
    out.append(
        "| eps rule | points/ring | points | spacing/a | eps/a | A11 | A12 | A22 | solve (s) |"
    )
    out.append("|---|---|---|---|---|---|---|---|---|")
    for fam in fams:
        rows = _family(data, f"study/{fam}")
        for npr, v in rows:
            out.append(
                f"| {fam} | {npr} | {v['n_points']} | {v['spacing_over_a']:.3f} | "
                f"{v['eps_over_a']:.3f} | {v['A11']:.3f} | {v['A12']:.3f} | {v['A22']:.3f} | "
                f"{v['seconds']:.0f} |"
            )
        hs = [v["spacing_over_a"] for _, v in rows]
        lim = {c: richardson(hs, [v[c] for _, v in rows]) for c in COEF}
        limits[fam] = lim
        cells = " | ".join(f"**{lim[c][0]:.3f}** (+-{lim[c][1]:.3f})" for c in COEF)
        out.append(f"| {fam} | h -> 0 (Richardson) | | 0 | | {cells} | |")
    ref_fam = "ratio=0.35"
    if ref_fam in limits:
        ref = {c: limits[ref_fam][c][0] for c in COEF}
        out.append(
            "\nReference continuum limit (eps = 0.35 x spacing, quadratic Richardson in h): "
            + ", ".join(f"{c} = {ref[c]:.3f}" for c in COEF)
            + ".\n"
        )
        out.append("Error at the default resolution (7 points per ring) against that limit:\n")
        out.append("| eps rule | A11 | A12 | A22 | all within 2%? |")
        out.append("|---|---|---|---|---|")
        for fam in fams:
            v = dict(_family(data, f"study/{fam}")).get(7)
            if v is None:
                continue
            errs = [v[c] / ref[c] - 1 for c in COEF]
            ok = "yes" if max(abs(e) for e in errs) < 0.02 else "no"
            out.append(f"| {fam} | " + " | ".join(f"{100 * e:+.1f}%" for e in errs) + f" | {ok} |")
        sb = data.get("sbt_conv/64")
        if sb:
            out.append(
                "\nSlender-body theory (n = 64): "
                + ", ".join(f"{c} = {sb[c]:.3f} ({100 * (sb[c] / ref[c] - 1):+.1f}%)" for c in COEF)
                + ".\n"
            )
        out.append("\n### Centreline coupling (rod.CentrelineCoupling) vs nodes\n")
        out.append("| eps/a | nodes | ds/a | A11 | A12 | A22 | vs tube limit |")
        out.append("|---|---|---|---|---|---|---|")
        _, _, length = helix(ISSUE["pitch"], ISSUE["axial"], 2)
        for e in ("1.65", "3.0"):
            for nseg, v in _family(data, f"centreline/eps={e}"):
                d = " / ".join(f"{100 * (v[c] / ref[c] - 1):+.1f}%" for c in COEF)
                out.append(
                    f"| {e} | {nseg + 1} | {length / nseg / ISSUE['a']:.2f} | {v['A11']:.3f} | "
                    f"{v['A12']:.3f} | {v['A22']:.3f} | {d} |"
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


def pitch_text(data):
    out = ["\n### Helix table (axial length 20 R, a = 0.063 R, untapered)\n"]
    out.append(
        "Tube: eps = 0.35 x spacing, Richardson limit from the resolutions listed (linear in h "
        "with 2, quadratic with 3). Differences relative to the tube limit.\n"
    )
    out.append(
        "| P/R | coef | tube (points/ring) | tube limit | SBT | GH | Lighthill "
        "| SBT | GH | Lighthill |"
    )
    out.append("|---|---|---|---|---|---|---|---|---|---|")
    table = {}
    for p in PITCHES:
        rows = _family(data, f"pitch/{p}/tube/ratio=0.35")
        if not rows or f"pitch/{p}/sbt" not in data:
            continue
        hs = [v["spacing_over_a"] for _, v in rows]
        for c in COEF:
            lim = richardson(hs, [v[c] for _, v in rows])[0]
            s, g, l_ = (data[f"pitch/{p}/{m}"][c] for m in ("sbt", "gray-hancock", "lighthill"))
            table[(p, c)] = (lim, s, g, l_)
            npr = ",".join(str(n) for n, _ in rows)
            out.append(
                f"| {p} | {c} | {rows[-1][1][c]:.2f} ({npr}) | {lim:.2f} | {s:.2f} | {g:.2f} | "
                f"{l_:.2f} | {100 * (s / lim - 1):+.1f}% | {100 * (g / lim - 1):+.1f}% | "
                f"{100 * (l_ / lim - 1):+.1f}% |"
            )
    _figure(table)
    extra = sorted(
        (int(k.split("/")[1]), v)
        for k, v in data.items()
        if k.startswith("pitch/") and "/tube/ratio=0.44/7" in k
    )
    if extra:
        out.append("\nCheck of eps = 0.44 h at 7 points per ring against the tube limit above:\n")
        out.append("| P/R | A11 | A12 | A22 |")
        out.append("|---|---|---|---|")
        for p, v in extra:
            if (p, "A11") in table:
                cells = " | ".join(f"{100 * (v[c] / table[(p, c)][0] - 1):+.1f}%" for c in COEF)
                out.append(f"| {p} | {cells} |")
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
