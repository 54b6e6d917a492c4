"""The sweep engine: chunks sharded over devices and hosts, resumable chunk files, CSV + JSON
results."""

from __future__ import annotations

import csv
import functools
import io
import json
import os
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import NamedTuple

import jax
import numpy as np
from jax.sharding import Mesh, NamedSharding
from jax.sharding import PartitionSpec as P

from .. import __version__
from .._cache import code_hash, key_hash, read_entry, write_entry
from ._points import OUTPUTS, PARAMETERS, Points, table
from ._quantities import Quantity, _complete, _get, _options

_FORMAT = 1  # chunk-file layout version


# ------------------------------------------------------------------------------ engine
def initialize_distributed(
    coordinator_address: str | None = None,
    num_processes: int | None = None,
    process_id: int | None = None,
) -> None:
    """Join a multi-host run (`jax.distributed.initialize`): call once per process, before
    any JAX computation and before importing other jaxflick modules (some create arrays at
    import, which starts JAX's backend), then `sweep` uses every host's devices.

    Missing arguments come from the environment: `JAX_COORDINATOR_ADDRESS` (host:port of
    process 0), `JAX_NUM_PROCESSES`, `JAX_PROCESS_ID`; else JAX's cluster detection (under
    SLURM: `SLURM_JOB_ID`, `SLURM_STEP_NODELIST`, `SLURM_NTASKS`, `SLURM_PROCID`,
    `SLURM_LOCALID`, `SLURM_STEP_NUM_NODES`; the coordinator is the first node of the step).
    On CPU hosts the cross-process gather uses gloo collectives (set here).
    """
    env = os.environ
    if num_processes is None and env.get("JAX_NUM_PROCESSES"):
        num_processes = int(env["JAX_NUM_PROCESSES"])
    if process_id is None and env.get("JAX_PROCESS_ID"):
        process_id = int(env["JAX_PROCESS_ID"])
    if env.get("JAX_PLATFORMS", "cpu").split(",")[0] in ("", "cpu"):
        jax.config.update("jax_cpu_collectives_implementation", "gloo")
    jax.distributed.initialize(
        coordinator_address=coordinator_address,
        num_processes=num_processes,
        process_id=process_id,
    )


@functools.lru_cache(maxsize=16)
def _program(q: Quantity, options_json: str, mesh: Mesh):
    """One compiled program per quantity, options and (process-local) mesh: the batch
    compute, jit-compiled with its inputs and outputs sharded along the point axis of
    `mesh`."""
    options = json.loads(options_json)

    def local(inputs):
        return q.compute(inputs, options)

    sharding = NamedSharding(mesh, P("points"))
    return jax.jit(local, in_shardings=sharding, out_shardings=sharding)


@functools.lru_cache(maxsize=16)
def _local_mesh(devices: tuple) -> Mesh:
    """The 1-D mesh of this process's devices among `devices`."""
    mine = [d for d in devices if d.process_index == jax.process_index()]
    return Mesh(np.asarray(mine, dtype=object), ("points",))


def _check_devices(devs) -> None:
    """Every process must own the same number of the sweep's devices (each computes one
    equal block of every chunk)."""
    per = np.bincount([d.process_index for d in devs], minlength=jax.process_count())
    if len(per) != jax.process_count() or per.min() < 1 or per.min() != per.max():
        raise ValueError(
            f"devices = {len(devs)} devices is invalid: every one of the "
            f"{jax.process_count()} processes must own the same number (>= 1) of them; "
            f"devices per process: {per.tolist()}"
        )


def _run_chunk(q, options, cols, rows, devices, chunk_size):
    """Outputs and result codes of the points `rows` (indices), on every device of
    `devices`.

    Every chunk is padded (with copies of its last point) to the same size, a multiple of
    the device count, so that one compilation serves all chunks. Each process computes one
    contiguous block of it on its own devices (a process-local mesh, so that no collective
    crosses hosts while the vmapped loops run), and the blocks are gathered at the end."""
    n_proc, me = jax.process_count(), jax.process_index()
    m = len(rows)
    n_pad = -(-chunk_size // len(devices)) * len(devices)
    idx = np.concatenate([rows, np.full(n_pad - m, rows[-1])])  # pad with the last point
    block = n_pad // n_proc
    mine = idx[me * block : (me + 1) * block]
    mesh = _local_mesh(tuple(devices))
    inputs = q.prepare({k: v[mine] for k, v in cols.items()}, options)
    inputs = jax.device_put(
        {k: np.asarray(a) for k, a in inputs.items()}, NamedSharding(mesh, P("points"))
    )
    out, code = _program(q, json.dumps(options, sort_keys=True), mesh)(inputs)
    out = {k: np.asarray(v, float) for k, v in out.items()}
    code = np.asarray(code, int)
    if n_proc > 1:
        from jax.experimental import multihost_utils

        out, code = multihost_utils.process_allgather((out, code), tiled=True)
    arrays = {k: np.asarray(v, float)[:m] for k, v in out.items()}
    code = np.asarray(code, int)[:m]
    for k in arrays:
        arrays[k] = np.where(code == 0, arrays[k], np.nan)
    arrays["result"] = code
    return arrays


class SweepResult(NamedTuple):
    """What a sweep returns.

    **Fields:**
    - `quantity`: its name; `points`: the `Points` swept; `parameters`: name -> (n,) SI
      values of every parameter used (given or Table I default).
    - `values`: output name -> (n,) SI values (NaN where the point failed).
    - `result`: (n,) int codes (0: ok) indexing `reasons`.
    - `computed_chunks`, `loaded_chunks`: chunk indices computed now / read from disk.
    - `settings`: the JSON-able settings (also `settings.json`); `files`: name -> path.
    """

    quantity: str
    points: Points
    parameters: dict[str, np.ndarray]
    values: dict[str, np.ndarray]
    result: np.ndarray
    reasons: tuple[str, ...]
    computed_chunks: tuple[int, ...]
    loaded_chunks: tuple[int, ...]
    settings: dict
    files: dict[str, Path]

    @property
    def ok(self) -> np.ndarray:
        """(n,) True where the point succeeded."""
        return self.result == 0

    @property
    def reason(self) -> list[str]:
        """Per-point reason text ("ok" for a success)."""
        return [self.reasons[c] for c in self.result]

    def figure_data(self, name: str | None = None, *, units: str = "si") -> dict:
        """Data for `jaxflick.plots.fig_sweep` (1-D and 2-D grids only): output `name`
        (default the quantity's main output) in `units` ("si" or "lab")."""
        if self.points.shape is None or len(self.points.shape) > 2:
            raise ValueError(
                "figure_data needs a 1-D or 2-D grid sweep; this sweep has "
                f"{'a table' if self.points.shape is None else self.points.shape}"
            )
        name = name or _get(self.quantity).main
        if name not in self.values:
            raise ValueError(f"name = {name!r} is invalid: one of {sorted(self.values)}")
        shape = self.points.shape

        def label(n, unit):
            u = unit.si if units == "si" else unit.lab
            return f"{n} ({u.replace('_per_', '/').replace('_', ' ')})" if u else n

        f = 1.0 if units == "si" else None
        axes = [
            (label(n, PARAMETERS[n].unit), v / (f or PARAMETERS[n].unit.factor))
            for n, v in self.points.axes
        ]
        out_unit = OUTPUTS[name]
        return {
            "axes": axes,
            "values": (self.values[name] / (f or out_unit.factor)).reshape(shape),
            "failed": (~self.ok).reshape(shape),
            "label": label(name, out_unit),
            "title": f"{self.quantity}: {self.points.n} points",
        }


def _csv_text(res: SweepResult, units: str) -> str:
    def head(name, unit):
        u = unit.si if units == "si" else unit.lab
        return f"{name}_{u}" if u else name

    def scale(unit):
        return 1.0 if units == "si" else unit.factor

    def num(x):  # SI: exact round trip; lab: 15 digits (drops the unit conversion's last bit)
        return repr(float(x)) if units == "si" else repr(float(f"{x:.15g}"))

    pcols = list(res.parameters)
    ocols = list(res.values)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(
        ["index"]
        + [head(p, PARAMETERS[p].unit) for p in pcols]
        + [head(o, OUTPUTS[o]) for o in ocols]
        + ["status", "reason"]
    )
    for i in range(res.points.n):
        row = [str(i)]
        row += [num(res.parameters[p][i] / scale(PARAMETERS[p].unit)) for p in pcols]
        row += [num(res.values[o][i] / scale(OUTPUTS[o])) for o in ocols]
        c = int(res.result[i])
        row += ["ok", ""] if c == 0 else ["failed", res.reasons[c]]
        w.writerow(row)
    return buf.getvalue()


def sweep(
    quantity: str | Quantity,
    points: Points | Mapping,
    *,
    options: Mapping | None = None,
    out_dir=None,
    chunk_size: int = 64,
    devices: Sequence | None = None,
    progress: bool = True,
    on_chunk: Callable[[int, dict], None] | None = None,
    csv_units: str = "si",
) -> SweepResult:
    """Evaluate `quantity` at every point, sharded over devices, resumable (module doc).

    **Arguments:**
    - `quantity`: a name in `QUANTITIES` ("kh_star", "hook_loads", "end_angles") or a
      `Quantity`.
    - `points`: `grid(...)`, `table(...)`, `read_table(path)`, or a dict (as `table`); SI.
    - `options`: the quantity's options (see `QUANTITIES[name].options`), e.g.
      `{"body_model": "spheroid", "flagellum_model": "rft"}` for closed-form k_H*.
    - `out_dir`: folder for `chunks/`, `results.csv`, `settings.json` (None: nothing
      written, nothing resumed).
    - `chunk_size`: points per chunk (>= 1): memory is bounded by one chunk's work.
    - `devices`: devices to shard over (default `jax.devices()`, all hosts').
    - `progress`: a tqdm bar (points done, rate, ETA) on process 0.
    - `on_chunk(index, arrays)`: called after each newly computed (and written) chunk.
    - `csv_units`: "si" (column suffixes `_m`, `_N_m`, ...) or "lab" (`_um`, `_pN_nm`, ...).

    **Returns:** `SweepResult`.

    **Raises:** `ValueError` for an unknown quantity, option or parameter, or an invalid
    point (named by its index and values), before anything is computed.
    """
    q = _get(quantity)
    opts = _options(q, options)
    if not isinstance(points, Points):
        points = table(points)
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1:
        raise ValueError(f"chunk_size = {chunk_size!r} is invalid: it must be an integer >= 1")
    if csv_units not in ("si", "lab"):
        raise ValueError(f"csv_units = {csv_units!r} is invalid: it must be 'si' or 'lab'")
    cols, given = _complete(q, points)
    devs = list(jax.devices() if devices is None else devices)
    _check_devices(devs)
    n = points.n
    chunks = [np.arange(s, min(s + chunk_size, n)) for s in range(0, n, chunk_size)]
    src = code_hash()
    keys = [
        {
            "format": _FORMAT,
            "quantity": q.name,
            "options": opts,
            "source": src,
            "points": {k: v[r] for k, v in sorted(cols.items())},
        }
        for r in chunks
    ]
    out_dir = None if out_dir is None else Path(out_dir)
    paths = [
        None if out_dir is None else out_dir / "chunks" / f"{q.name}-{i:05d}-{key_hash(k)}.npz"
        for i, k in enumerate(keys)
    ]
    done = [None if p is None else read_entry(p, k) for p, k in zip(paths, keys)]
    if jax.process_count() > 1:  # every process computes the same chunks: process 0 decides
        from jax.experimental import multihost_utils

        mask = np.array([d is not None for d in done])
        mask = np.asarray(multihost_utils.broadcast_one_to_all(mask))
        done = [d if m else None for d, m in zip(done, mask)]
    loaded = tuple(i for i, d in enumerate(done) if d is not None)
    lead = jax.process_index() == 0
    from tqdm.auto import tqdm

    t0 = time.perf_counter()
    bar = tqdm(
        total=n,
        initial=sum(len(chunks[i]) for i in loaded),
        unit="point",
        desc=f"sweep {q.name}",
        disable=not (progress and lead),
    )
    computed = []
    try:
        for i, rows in enumerate(chunks):
            if done[i] is not None:
                continue
            arrays = _run_chunk(q, opts, cols, rows, devs, chunk_size)
            if paths[i] is not None and lead:
                write_entry(paths[i], keys[i], arrays)
            done[i] = arrays
            computed.append(i)
            bar.update(len(rows))
            if on_chunk is not None:
                on_chunk(i, arrays)
    finally:
        bar.close()
    names = list(q.outputs)
    values = {o: np.concatenate([d[o] for d in done]) for o in names}
    result = np.concatenate([d["result"] for d in done]).astype(int)
    if q.finish is not None:
        values.update(q.finish(cols, given, values))
    settings = {
        "quantity": q.name,
        "description": q.description,
        "options": opts,
        "parameters_given": sorted(given),
        "parameters": {p: PARAMETERS[p].doc for p in cols},
        "grid": None if points.axes is None else {name: v.tolist() for name, v in points.axes},
        "n_points": n,
        "chunk_size": chunk_size,
        "n_chunks": len(chunks),
        "computed_chunks": computed,
        "loaded_chunks": list(loaded),
        "failed_points": int(np.sum(result != 0)),
        "devices": len(devs),
        "processes": jax.process_count(),
        "platform": devs[0].platform,
        "source_hash": src,
        "jaxflick_version": __version__,
        "csv_units": csv_units,
        "wall_time_s": time.perf_counter() - t0,
    }
    files = {}
    res = SweepResult(
        q.name,
        points,
        cols,
        values,
        result,
        q.reasons() if callable(q.reasons) else tuple(q.reasons),
        tuple(computed),
        loaded,
        settings,
        files,
    )
    if out_dir is not None and lead:
        out_dir.mkdir(parents=True, exist_ok=True)
        files["csv"] = out_dir / "results.csv"
        files["settings"] = out_dir / "settings.json"
        files["csv"].write_text(_csv_text(res, csv_units))
        files["settings"].write_text(json.dumps(settings, indent=2) + "\n")
    return res
