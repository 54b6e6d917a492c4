"""`jaxflick reproduce`: run every stage of the paper's pipeline, resumably.

Each stage is a module in this package exposing `run(out: Path, quick: bool) -> dict`; it
writes its figures into `out` and returns JSON-serialisable summary entries. A finished stage
leaves `out/.stages/<name>.json`; a later call with the same `quick` flag and the same package
code (`_cache.code_hash`) re-uses it instead of recomputing (delete the file, or pass
`force=True`, to redo it); a stage written by other code is recomputed.
`summary.json` collects every stage's entries; `report.md` tabulates every paper comparison.

The stages are independent (each computes what it needs, through the shared on-disk caches),
so with `jobs` > 1 they run in that many worker processes at once, the longest first; a
stage's numbers do not depend on which process runs it.
"""

from __future__ import annotations

import importlib
import json
import multiprocessing
import os
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path

from tqdm.auto import tqdm

from ._report import write_report

# (stage name, module) in dependency order. Stages are added here as capabilities land.
STAGES: tuple[tuple[str, str], ...] = (
    ("hook", "jaxflick.reproduce.hook"),
    ("hydrodynamics", "jaxflick.reproduce.hydrodynamics"),
    ("stability", "jaxflick.reproduce.stability"),
    ("flexible", "jaxflick.reproduce.flexible"),
    ("runs", "jaxflick.reproduce.runs"),
    ("flick", "jaxflick.reproduce.flick"),
    ("flick-floquet", "jaxflick.reproduce.flick_floquet"),
)
# Stages that a run does only when named (`stages=[...]`, `--stages`), in both modes: the
# coupled swimmer's flick runs take about an hour on 2 cores (quick mode: a 0.3 ms check
# that the coupled model runs, two minutes of compilation), its Floquet onset about half an
# hour (quick mode: 15-20 minutes).
OPT_IN = ("flick", "flick-floquet")
# Order in which worker processes take stages (`jobs` > 1): the longest first.
LONGEST_FIRST = (
    "flick",
    "flick-floquet",
    "stability",
    "runs",
    "flexible",
    "hydrodynamics",
    "hook",
)


def _run_stage(module: str, out: str, quick: bool) -> tuple[dict, dict]:
    """Run one stage (in this process or a worker): (summary entries, stage timings)."""
    t0 = time.perf_counter()
    result = dict(importlib.import_module(module).run(Path(out), quick))
    stage_times = dict(result.pop("timings", {}))
    stage_times["wall_time_s"] = round(time.perf_counter() - t0, 2)
    return result, stage_times


def _run_parallel(todo, out: Path, quick: bool, jobs: int, record) -> None:
    """Run the stages `todo` ((name, module) pairs) in `jobs` worker processes, longest
    first, calling `record(name, result, timings)` as each finishes. After a failure no new
    stage starts; the running ones finish and are recorded; then the failure is raised."""
    rank = {n: i for i, n in enumerate(LONGEST_FIRST)}
    todo = sorted(todo, key=lambda nm: rank.get(nm[0], len(rank)))
    previous = os.environ.get("TQDM_DISABLE")
    os.environ["TQDM_DISABLE"] = "1"  # the workers' own bars would interleave; stages report here
    try:
        pool = ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("spawn"))
        with pool:
            running = {pool.submit(_run_stage, m, str(out), quick): n for n, m in todo}
            for name, _ in todo[:jobs]:
                tqdm.write(f"[{name}] started")
            error = None
            while running:
                done, _ = wait(running, return_when=FIRST_COMPLETED)
                for fut in done:
                    name = running.pop(fut)
                    if fut.cancelled():
                        continue
                    try:
                        result, stage_times = fut.result()
                    except Exception as exc:  # noqa: BLE001 (re-raised below)
                        error = error or exc
                        tqdm.write(f"[{name}] failed: {exc}")
                        for other in running:
                            other.cancel()
                        continue
                    record(name, result, stage_times)
    finally:
        if previous is None:
            os.environ.pop("TQDM_DISABLE", None)
        else:
            os.environ["TQDM_DISABLE"] = previous
    if error is not None:
        raise error


def _stage_file(out: Path, name: str) -> Path:
    return out / ".stages" / f"{name}.json"


def _finished(marker: Path, quick: bool, version: str):
    """The saved result of a stage finished earlier with the same mode and code, or None."""
    if not marker.exists():
        return None
    try:
        saved = json.loads(marker.read_text())
    except json.JSONDecodeError:
        return None
    if saved.get("quick") == quick and saved.get("version") == version and "result" in saved:
        return saved["result"]
    return None


def _check_writable(out: Path) -> None:
    """`OSError` naming `out` unless files can be created in it."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as err:
        raise OSError(err.errno, f"--out folder {out} is not writable: {err.strerror}") from err


def reproduce(out, *, quick: bool = False, force: bool = False, stages=None, jobs: int = 1) -> dict:
    """Run the pipeline into folder `out`; returns the summary also written to summary.json.

    **Arguments:**

    - `out`: folder (created).
    - `quick`: the same models at coarse resolutions (minutes; the resolutions are in the
      summary).
    - `force`: ignore finished stages.
    - `stages`: names to run, in pipeline order (default: all but `OPT_IN`).
    - `jobs`: stages run at once, each in its own worker process (1: one after the other in
      this process).

    **Returns:** the summary dict. It holds results only, so the same inputs and code give
    the same file; stage wall times go to `timings.json`.

    **Raises:** `ValueError` for an unknown stage or a bad `jobs`; `OSError` naming the file
    when `out` or a file in it cannot be written (finished stages and earlier files are
    kept); a stage's own error when it fails (the stages finished before it are kept).
    """
    from .. import __version__
    from .._cache import code_hash
    from .._io import write_text

    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs = {jobs!r} is invalid: it must be an integer >= 1")
    version = code_hash()
    out = Path(out)
    names = [n for n, _ in STAGES]
    if stages is not None:
        unknown = sorted(set(stages) - set(names))
        if unknown:
            raise ValueError(f"stages = {unknown} unknown; valid stages are {names}")
    _check_writable(out)
    if stages is None:
        stages = [n for n in names if n not in OPT_IN]
    chosen = [(n, m) for n, m in STAGES if n in stages]
    summary = {"jaxflick_version": __version__, "code_hash": version, "quick": quick, "stages": {}}
    summary_path = out / "summary.json"
    timings_path = out / "timings.json"
    try:
        timings = json.loads(timings_path.read_text())
    except (OSError, json.JSONDecodeError):
        timings = {}
    chosen_names = {n for n, _ in chosen}
    results = {}
    bar = tqdm(total=len(chosen), desc="reproduce", unit="stage")

    def record(name, result, stage_times):
        timings[name] = dict(stage_times, quick=quick)
        marker = _stage_file(out, name)
        marker.parent.mkdir(exist_ok=True)
        write_text(
            marker, json.dumps({"quick": quick, "version": version, "result": result}, indent=1)
        )
        write_text(timings_path, json.dumps(timings, indent=2))
        tqdm.write(f"[{name}] done in {stage_times['wall_time_s']} s")
        results[name] = result
        bar.update()

    todo = []
    for name, module in chosen:
        marker = _stage_file(out, name)
        result = None if force else _finished(marker, quick, version)
        if result is not None:
            tqdm.write(f"[{name}] finished earlier, re-used ({marker})")
            results[name] = result
            bar.update()
        else:
            todo.append((name, module))
    try:
        if jobs > 1 and len(todo) > 1:
            _run_parallel(todo, out, quick, min(jobs, len(todo)), record)
        else:
            for name, module in todo:
                record(name, *_run_stage(module, str(out), quick))
    finally:
        bar.close()
    summary["stages"] = {n: results[n] for n, _ in chosen}
    # stages not chosen this time but finished earlier in `out` stay in the summary
    merged = {}
    for n in names:
        r = (
            summary["stages"][n]
            if n in chosen_names
            else _finished(_stage_file(out, n), quick, version)
        )
        if r is not None:
            merged[n] = r
    summary["stages"] = merged
    write_text(summary_path, json.dumps(summary, indent=2))
    write_report(summary, out / "report.md", timings=timings)
    return summary
