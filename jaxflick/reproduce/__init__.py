"""`jaxflick reproduce`: run every stage of the paper's pipeline, resumably.

Each stage is a module in this package exposing `run(out: Path, quick: bool) -> dict`; it
writes its figures into `out` and returns JSON-serialisable summary entries. A finished stage
leaves `out/.stages/<name>.json`; a later call with the same `quick` flag and package version
re-uses it instead of recomputing (delete the file, or pass `force=True`, to redo it).
`summary.json` collects every stage's entries; `report.md` tabulates every paper comparison.
"""

from __future__ import annotations

import importlib
import json
import time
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
)


def _stage_file(out: Path, name: str) -> Path:
    return out / ".stages" / f"{name}.json"


def _finished(marker: Path, quick: bool, version: str):
    """The saved result of a stage finished earlier with the same mode and version, or None."""
    if not marker.exists():
        return None
    try:
        saved = json.loads(marker.read_text())
    except json.JSONDecodeError:
        return None
    if saved.get("quick") == quick and saved.get("version") == version and "result" in saved:
        return saved["result"]
    return None


def reproduce(out, *, quick: bool = False, force: bool = False, stages=None) -> dict:
    """Run the pipeline into folder `out`; returns the summary dict also written to summary.json.

    **Arguments:** `out` (folder, created), `quick` (small sizes, for tests), `force` (ignore
    finished stages), `stages` (names to run; default all, in order).
    """
    from .. import __version__

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    names = [n for n, _ in STAGES]
    if stages is not None:
        unknown = sorted(set(stages) - set(names))
        if unknown:
            raise ValueError(f"stages = {unknown} unknown; valid stages are {names}")
    chosen = [(n, m) for n, m in STAGES if stages is None or n in stages]
    summary = {"jaxflick_version": __version__, "quick": quick, "stages": {}}
    summary_path = out / "summary.json"
    chosen_names = {n for n, _ in chosen}
    for name, module in tqdm(chosen, desc="reproduce", unit="stage"):
        marker = _stage_file(out, name)
        result = None if force else _finished(marker, quick, __version__)
        if result is not None:
            tqdm.write(f"[{name}] finished earlier, re-used ({marker})")
        if result is None:
            t0 = time.perf_counter()
            result = importlib.import_module(module).run(out, quick)
            result = dict(result, wall_time_s=round(time.perf_counter() - t0, 2))
            marker.parent.mkdir(exist_ok=True)
            marker.write_text(
                json.dumps({"quick": quick, "version": __version__, "result": result}, indent=1)
            )
            tqdm.write(f"[{name}] done in {result['wall_time_s']} s")
        summary["stages"][name] = result
        summary_path.write_text(json.dumps(summary, indent=2))
    # stages not chosen this time but finished earlier in `out` stay in the summary
    merged = {}
    for n in names:
        r = (
            summary["stages"][n]
            if n in chosen_names
            else _finished(_stage_file(out, n), quick, __version__)
        )
        if r is not None:
            merged[n] = r
    summary["stages"] = merged
    summary_path.write_text(json.dumps(summary, indent=2))
    write_report(summary, out / "report.md")
    return summary
