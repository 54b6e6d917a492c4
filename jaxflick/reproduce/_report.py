"""report.md: every paper comparison found in the summary, ours beside the paper's, and a
separate pipeline demonstration on synthetic data.

A stage reports a comparison with the paper as a dict with keys "ours" and "paper" (and
optionally "note", "unit"); "paper" is a number, a [low, high] range (flagged when "ours" is
outside it) or an inequality such as "< 1". A result on synthetic data is a dict with "ours"
and "truth" (a fit against the generator's known truth) or "nominal" (a recovery metric
against its nominal value), or any comparison marked "synthetic": true; these go in the
pipeline-demonstration section, never beside the paper's numbers.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

from .._io import write_text


def _entries(tree, keys, path=()):
    if isinstance(tree, dict):
        if "ours" in tree and any(k in tree for k in keys):
            yield path, tree
            return
        for key, value in tree.items():
            yield from _entries(value, keys, path + (str(key),))


def _fmt(x) -> str:
    if isinstance(x, bool) or x is None:
        return str(x)
    if isinstance(x, int | float):
        return f"{x:.4g}"
    if isinstance(x, list | tuple):
        return "[" + ", ".join(_fmt(v) for v in x) + "]"
    return str(x)


def _number(x):
    return isinstance(x, int | float) and not isinstance(x, bool)


def _difference(ours, paper) -> str:
    """Relative difference for a number, inside/OUTSIDE for a range, yes/NO for an inequality."""
    if _number(ours) and _number(paper):
        if paper != 0 and math.isfinite(ours):
            return f"{100 * (ours - paper) / abs(paper):+.1f}%"
        return _fmt(ours - paper)
    if _number(ours) and isinstance(paper, list | tuple) and len(paper) == 2:
        lo, hi = paper
        if ours < lo:
            return f"**OUTSIDE** ({100 * (ours - lo) / abs(lo):+.1f}% below the range)"
        if ours > hi:
            return f"**OUTSIDE** ({100 * (ours - hi) / abs(hi):+.1f}% above the range)"
        return "inside"
    if _number(ours) and isinstance(paper, str):
        m = re.fullmatch(r"\s*([<>]=?)\s*([-+0-9.eE]+)\s*", paper)
        if m:
            op, v = m.group(1), float(m.group(2))
            ok = {"<": ours < v, "<=": ours <= v, ">": ours > v, ">=": ours >= v}[op]
            return "satisfied" if ok else "**NOT satisfied**"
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
        "principles by the package. Range targets are flagged when ours is outside them.",
        "Results on synthetic data are not compared with the paper: they are in the pipeline",
        "demonstration section at the end.",
        "",
        "| stage | quantity | ours | paper | difference | note |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    demo = []
    for stage, result in summary.get("stages", {}).items():
        for key, entry in _entries(result, ("paper", "truth", "nominal")):
            name = ".".join(key) or stage
            unit = entry.get("unit", "")
            note = entry.get("note", "").replace("|", "/")
            label = f"{name}{f' ({unit})' if unit else ''}"
            if "paper" in entry and not entry.get("synthetic"):
                lines.append(
                    f"| {stage} | {label} | {_fmt(entry['ours'])} | {_fmt(entry['paper'])} | "
                    f"{_difference(entry['ours'], entry['paper'])} | {note} |"
                )
                continue
            ref_key = next(k for k in ("truth", "nominal", "paper") if k in entry)
            ref = entry[ref_key]
            diff = ""
            if ref_key == "nominal" and _number(entry["ours"]) and _number(ref):
                diff = f"{100 * (entry['ours'] - ref):+.1f} points" if ref else _fmt(entry["ours"])
            elif ref_key == "paper":
                diff = _difference(entry["ours"], ref)
            demo.append(
                f"| {stage} | {label} | {_fmt(entry['ours'])} | {ref_key} {_fmt(ref)} | "
                f"{diff} | *synthetic* {note} |"
            )
    if demo:
        lines += [
            "",
            "## Pipeline demonstration on synthetic data (not a comparison with the paper)",
            "",
            "Synthetic tables drawn by committed code with a known truth (in the table's",
            "header, never read by the fit): fitted values or bounds against that truth, and",
            "recovery metrics (interval coverage, bias) against their nominal values.",
            "",
            "| stage | quantity | ours | reference | difference | note |",
            "| --- | --- | --- | --- | --- | --- |",
            *demo,
        ]
    if timings:
        lines += ["", "Stage wall times (s, this machine):", ""]
        lines += [f"- {n}: {t.get('wall_time_s')}" for n, t in timings.items()]
    text = "\n".join(lines) + "\n"
    write_text(path, text)
    return text
