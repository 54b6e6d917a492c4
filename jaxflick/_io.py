"""Writing result files so that a failed write never destroys an earlier result.

Every file is written beside its target under a temporary name and moved into place only when
complete (`os.replace`, atomic on one filesystem): a full disk or a killed process leaves the
previous version intact. A failure raises `OSError` naming the file.
"""

from __future__ import annotations

import contextlib
import math
import os
from pathlib import Path

__all__ = ["finite_or_none", "save_figure", "write_text"]


def _tmp(path: Path) -> Path:
    return path.with_name(f".{path.stem}.tmp{path.suffix}")


def _commit(tmp: Path, path: Path, write) -> Path:
    try:
        write(tmp)
        os.replace(tmp, path)
    except OSError as err:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        reason = err.strerror or str(err)
        raise OSError(err.errno, f"could not write {path}: {reason}") from err
    return path


def write_text(path, text: str) -> Path:
    """Write `text` (UTF-8) to `path` atomically. **Raises:** `OSError` naming the file."""
    path = Path(path)
    return _commit(_tmp(path), path, lambda p: p.write_text(text, encoding="utf-8"))


def save_figure(fig, path, **savefig_kwargs) -> Path:
    """Save a Matplotlib figure to `path` atomically and close it.

    **Arguments:** `fig`, `path` (the format follows its suffix), keywords for `savefig`.

    **Raises:** `OSError` naming the file (the previous file, if any, is kept).
    """
    import matplotlib.pyplot as plt

    path = Path(path)
    fmt = path.suffix.lstrip(".") or None
    try:
        return _commit(_tmp(path), path, lambda p: fig.savefig(p, format=fmt, **savefig_kwargs))
    finally:
        plt.close(fig)


def finite_or_none(x):
    """float(x), or None where x is NaN or infinite (null in JSON; `json` would write NaN)."""
    return float(x) if math.isfinite(x) else None
