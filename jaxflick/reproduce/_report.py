"""report.md: every paper comparison found in the summary, ours beside the paper's.

A stage reports a comparison as a dict with keys "ours" and "paper" (and optionally "note",
"unit", "synthetic"); this module walks the summary, collects them and writes a Markdown table
with the difference. Entries fed by synthetic data are marked as such.
"""

from __future__ import annotations

import math
from pathlib import Path

from .._io import write_text


def finite_or_none(x):
    """float(x), or None where x is NaN or infinite (null in JSON; `json` would write NaN)."""
    return float(x) if math.isfinite(x) else None


def _comparisons(tree, path=()):
    if isinstance(tree, dict):
        if "ours" in tree and "paper" in tree:
            yield path, tree
            return
        for key, value in tree.items():
            yield from _comparisons(value, path + (str(key),))


def _fmt(x) -> str:
    if isinstance(x, bool) or x is None:
        return str(x)
    if isinstance(x, int | float):
        return f"{x:.4g}"
    if isinstance(x, list | tuple):
        return "[" + ", ".join(_fmt(v) for v in x) + "]"
    return str(x)


def _difference(ours, paper) -> str:
    if (
        isinstance(ours, int | float)
        and isinstance(paper, int | float)
        and not isinstance(ours, bool)
    ):
        if paper != 0 and math.isfinite(ours):
            return f"{100 * (ours - paper) / abs(paper):+.1f}%"
        return _fmt(ours - paper)
    return ""


def write_report(summary: dict, path: Path, *, timings: dict | None = None) -> str:
    """Write report.md for `summary` (and the stage wall times `timings`, if given) to `path`;
    returns the text."""
    lines = [
        "# jaxflick reproduction report",
        "",
        f"jaxflick {summary.get('jaxflick_version')}; "
        f"{'quick (small sizes, not converged)' if summary.get('quick') else 'full'} run.",
        "",
        "Every number below that the paper states is a target; ours is computed from first",
        "principles by the package. Rows marked *synthetic* are fed by the synthetic stand-in",
        "run table (the per-run data of Son et al. 2013 are not available here) and are not",
        "measurements.",
        "",
        "| stage | quantity | ours | paper | difference | note |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for stage, result in summary.get("stages", {}).items():
        for key, entry in _comparisons(result):
            name = ".".join(key) or stage
            unit = entry.get("unit", "")
            note = entry.get("note", "")
            if entry.get("synthetic"):
                note = ("*synthetic* " + note).strip()
            lines.append(
                f"| {stage} | {name}{f' ({unit})' if unit else ''} | {_fmt(entry['ours'])} | "
                f"{_fmt(entry['paper'])} | {_difference(entry['ours'], entry['paper'])} | "
                f"{note.replace('|', '/')} |"
            )
    if timings:
        lines += ["", "Stage wall times (s, this machine):", ""]
        lines += [f"- {n}: {t.get('wall_time_s')}" for n, t in timings.items()]
    text = "\n".join(lines) + "\n"
    write_text(path, text)
    return text
