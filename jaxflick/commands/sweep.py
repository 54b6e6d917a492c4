"""`jaxflick sweep QUANTITY`: a parameter sweep over a grid or a table, sharded, resumable."""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def register(subparsers):
    from ..sweep import PARAMETERS, QUANTITIES

    names = ", ".join(f"{p} ({s.unit.lab})" if s.unit.lab else p for p, s in PARAMETERS.items())
    p = subparsers.add_parser(
        "sweep",
        help="evaluate k_H*, hook loads or hook end angles over a grid or table of parameters",
        description=(
            "Evaluate a quantity at every point of a grid (--grid, repeated: the outer "
            "product) or a table (--table CSV, one row per point, e.g. one per imaged cell), "
            "split over all JAX devices (and hosts with --distributed), in chunks written to "
            "OUT/chunks as they finish: rerunning the same command computes only the "
            "missing chunks. Writes OUT/results.csv (one row per point, lab units, status "
            "and reason of failed points), OUT/settings.json and, for 1-D and 2-D grids, "
            f"OUT/sweep.png. Quantities: {', '.join(sorted(QUANTITIES))}. Parameters (lab "
            f"units): {names}; missing ones take Table I values."
        ),
    )
    p.add_argument("quantity", choices=sorted(QUANTITIES), help="what to compute")
    p.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="NAME=SPEC",
        help="a grid axis in lab units: NAME=START:STOP:NUM (linspace) or NAME=V1,V2,...",
    )
    p.add_argument(
        "--table",
        type=Path,
        default=None,
        help="CSV of points: header of parameter names with unit suffixes (body_length_um, "
        "speed_um_per_s, k_h, ...), one row per point",
    )
    p.add_argument(
        "--out", type=Path, default=None, help="output folder (resumable; required to sweep)"
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="OPTION=VALUE",
        help="a quantity option, VALUE as JSON or text, e.g. body_model=spheroid, "
        "k_range=[0.3,1.5] (see the list printed by --list-options)",
    )
    p.add_argument("--list-options", action="store_true", help="print the options and exit")
    p.add_argument("--chunk-size", type=int, default=64, help="points per chunk (64)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-figure", action="store_true", help="do not draw sweep.png")
    p.add_argument(
        "--distributed",
        action="store_true",
        help="join a multi-host run first (jax.distributed.initialize; SLURM or "
        "JAX_COORDINATOR_ADDRESS / JAX_NUM_PROCESSES / JAX_PROCESS_ID, see README)",
    )
    p.set_defaults(func=_main)


def _axis(spec: str, PARAMETERS):
    import numpy as np

    if "=" not in spec:
        raise ValueError(f"--grid {spec!r} is invalid: write NAME=START:STOP:NUM or NAME=V1,V2")
    name, vals = (s.strip() for s in spec.split("=", 1))
    if name not in PARAMETERS:
        raise ValueError(f"--grid {spec!r}: unknown parameter {name!r}; one of {list(PARAMETERS)}")
    factor = PARAMETERS[name].unit.factor
    try:
        if ":" in vals:
            start, stop, num = vals.split(":")
            if int(num) < 1:
                raise ValueError
            values = np.linspace(float(start), float(stop), int(num))
        else:
            values = np.array([float(v) for v in vals.split(",")])
    except ValueError:
        raise ValueError(
            f"--grid {spec!r} is invalid: write NAME=START:STOP:NUM (NUM >= 1) or NAME=V1,V2"
        ) from None
    return name, values * factor


def _option(spec: str):
    if "=" not in spec:
        raise ValueError(f"--set {spec!r} is invalid: write OPTION=VALUE")
    key, raw = (s.strip() for s in spec.split("=", 1))
    try:
        value = json.loads(raw)
    except json.JSONDecodeError:
        value = raw
    return key, value


def _main(args: argparse.Namespace) -> int:
    from .. import sweep as sw

    q = sw.QUANTITIES[args.quantity]
    if args.list_options:
        print(f"{q.name}: {q.description}")
        for k, v in q.options.items():
            print(f"  {k} = {json.dumps(v)}")
        return 0
    if args.out is None:
        raise ValueError("--out is required: the folder for results.csv, settings.json, chunks/")
    if bool(args.grid) == (args.table is not None):
        raise ValueError("give either --grid (one or more) or --table, not both or neither")
    if args.distributed:
        sw.initialize_distributed()
    if args.table is not None:
        points = sw.read_table(args.table)
    else:
        axes = dict(_axis(s, sw.PARAMETERS) for s in args.grid)
        if len(axes) != len(args.grid):
            raise ValueError("--grid names a parameter twice; give each axis once")
        points = sw.grid(**axes)
    options = dict(_option(s) for s in args.set)
    res = sw.sweep(
        q.name,
        points,
        options=options,
        out_dir=args.out,
        chunk_size=args.chunk_size,
        progress=not args.no_progress,
        csv_units="lab",
    )
    if not res.files:  # not process 0 of a multi-host run
        return 0
    n_fail = int((~res.ok).sum())
    print(
        f"{q.name}: {points.n} points, {len(res.computed_chunks)} chunks computed, "
        f"{len(res.loaded_chunks)} read back, {n_fail} failed, on "
        f"{res.settings['devices']} device(s) in {res.settings['processes']} process(es)"
    )
    for code in sorted(set(res.result.tolist()) - {0}):
        print(f"  failed ({int((res.result == code).sum())}): {res.reasons[code]}")
    figure = points.shape is not None and len(points.shape) <= 2 and not args.no_figure
    if figure:
        from ..plots import fig_sweep

        path = Path(args.out) / "sweep.png"
        fig_sweep(res.figure_data(units="lab")).savefig(path, dpi=120)
        res.files["figure"] = path
    for k, path in res.files.items():
        print(f"{k}: {path}")
    return 0
