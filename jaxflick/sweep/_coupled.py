"""The sweep quantity `coupled_kh_star`: the onset k_H** of the coupled body + hook +
flagellum swimmer (`flick.critical_kh`) per distinct geometry, with the rigid-flagellum
k_H* of the same discretization."""

from __future__ import annotations

import numpy as np

from ._points import _GEOMETRY
from ._quantities import (
    _FLAGELLUM_COLUMNS,
    Quantity,
    _body,
    _flagellum,
    _unique_rows,
    register,
)

# ---- onset k_H** of the coupled body + hook + flagellum swimmer (flick.critical_kh)
_COUPLED_REASONS = (
    "ok",
    "k_range does not bracket the onset (no change of stability over it: widen k_range)",
    "the periodic orbit or the onset search did not converge",
)


def _prep_coupled_kh_star(rows, options):
    """`flick.critical_kh` once per distinct geometry of this process's rows, on the host
    (each is several Floquet analyses of the coupled swimmer, long: see the quantity), and
    the rigid-flagellum k_H* of the same model's discretization
    (`flick.rigid_flagellum_swimmer`)."""
    from .. import flick, stability

    res = options["resolution"]
    if res not in flick.RESOLUTIONS:
        raise ValueError(
            f"options['resolution'] = {res!r} is invalid: one of {sorted(flick.RESOLUTIONS)}"
        )
    n_hook, n_flag, n_body = flick.RESOLUTIONS[res]
    kw = {k: options[k] for k in ("k_tol", "n_steps", "pieces") if options[k] is not None}
    kw["probe"] = None  # k_H** only: no side analyses
    if options["k_range"] is not None and options["k_range_rigid"] is not None:
        raise ValueError("options 'k_range' and 'k_range_rigid' are exclusive: give one")
    if options["k_range"] is not None:
        kw["k_range"] = tuple(options["k_range"])
    rel = options["k_range_rigid"]
    if rel is not None:
        rel = tuple(float(x) for x in rel)
        if len(rel) != 2 or not 0.0 < rel[0] < rel[1]:
            raise ValueError(
                f"options['k_range_rigid'] = {options['k_range_rigid']!r} is invalid: need "
                "(lo, hi) with 0 < lo < hi, multiples of each geometry's rigid k_H*"
            )
    uniq, inv = _unique_rows(rows, _GEOMETRY)
    found = []  # (k_H**, onset frequency, rigid k_H*, result code) per distinct geometry
    for u in uniq:
        g = dict(zip(_GEOMETRY, (float(x) for x in u)))
        model = flick.flick_swimmer(
            body=_body(g["body_length"], g["body_width"]),
            flagellum=_flagellum(*[g[c] for c in _FLAGELLUM_COLUMNS]),
            n_hook=n_hook,
            n_flagellum=n_flag,
            n_body=n_body,
        )
        k_rigid = float(stability.critical_kh(flick.rigid_flagellum_swimmer(model)).k_h)
        if rel is not None:
            kw["k_range"] = (rel[0] * k_rigid, rel[1] * k_rigid)
        try:
            r = flick.critical_kh(model, **kw)
            found.append((float(r.k_h), float(r.frequency), k_rigid, 0))
        except flick.OnsetNotBracketedError:
            found.append((np.nan, np.nan, k_rigid, 1))
        except RuntimeError:
            found.append((np.nan, np.nan, k_rigid, 2))
    k, freq, k_rigid, code = (np.asarray(c) for c in zip(*found))
    inv = inv.ravel()
    return {
        "coupled_k_h_star": k[inv],
        "onset_frequency": freq[inv],
        "rigid_k_h_star": k_rigid[inv],
        "code": code.astype(np.int32)[inv],
    }


def _compute_coupled_kh_star(inp, options):
    del options
    names = ("coupled_k_h_star", "onset_frequency", "rigid_k_h_star")
    return {n: inp[n] for n in names}, inp["code"]


register(
    Quantity(
        name="coupled_kh_star",
        description="onset k_H** of the flick in the coupled body + hook + flagellum swimmer "
        "(flick.critical_kh: Floquet multipliers of the forward run's periodic orbit, beyond "
        "the paper; the typical motor torque held constant, params.Motor()), with "
        "onset_frequency (Hz) the rate at which the growing mode turns relative to the "
        "orbit, and rigid_k_h_star, the paper's rigid-flagellum k_H* of the same "
        "discretization (flick.rigid_flagellum_swimmer), to read k_H** against: the 'small' "
        "resolution's 6 flagellum segments do not resolve the helix ('helix' does). Long: "
        "15-60 min per geometry at 'small', about half an hour at 'helix' (five analyses, "
        "beside another job), on 2 cores; use "
        "chunk_size 1 so that every finished point is kept. k_range: the search's bracket; "
        "k_range_rigid: the bracket as multiples of each geometry's rigid k_H* (at 'helix' "
        "k_H** is ~1.25 of it at Table I: [1.12, 1.36] brackets it there)",
        parameters=_GEOMETRY,
        outputs=("coupled_k_h_star", "onset_frequency", "rigid_k_h_star"),
        options={
            "resolution": "small",
            "k_range": None,
            "k_range_rigid": None,
            "k_tol": None,
            "n_steps": None,
            "pieces": None,
        },
        prepare=_prep_coupled_kh_star,
        compute=_compute_coupled_kh_star,
        reasons=_COUPLED_REASONS,
        main="coupled_k_h_star",
    )
)
