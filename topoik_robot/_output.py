"""Output folders: checked before the work, filled all at once after it.

:func:`check_output_dir` fails fast (before a long run) on a path that is an existing
file, lies below a file, or cannot be written. :func:`staged_dir` collects a result's
files in a hidden temporary folder beside the target and moves them in only when every
file was written, so an error half-way leaves nothing half-written behind.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from .errors import OutputError


def _existing_ancestor(path: Path) -> Path:
    p = path.absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def check_output_dir(path: str | Path, what: str = "--out") -> Path:
    """``path`` as a Path when it is (or can be made) a writable folder; else OutputError.

    Nothing is left behind: the probe folder is removed again.
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise OutputError(f"{what} {p} is an existing file, not a folder")
    base = _existing_ancestor(p)
    if not base.is_dir():
        raise OutputError(f"{what} {p}: {base} is a file, not a folder")
    try:
        probe = tempfile.mkdtemp(prefix=".topoik-probe-", dir=base)
        os.rmdir(probe)
    except OSError as exc:
        raise OutputError(f"{what} {p}: cannot write into {base}: "
                          f"{exc.strerror or exc}") from None
    return p


def check_output_file(path: str | Path, what: str = "output", *,
                      new_folder: bool = True) -> Path:
    """``path`` as a Path when a file can be written there; else OutputError.

    With ``new_folder`` its folder may be made by the writer; without, it must exist.
    """
    p = Path(path)
    if p.is_dir():
        raise OutputError(f"{what} {p} is a folder, not a file")
    folder = p.parent if str(p.parent) else Path(".")
    if not new_folder and not folder.is_dir():
        raise OutputError(f"{what} {p}: cannot write: no such folder {folder}")
    if p.exists() and not os.access(p, os.W_OK):
        raise OutputError(f"{what} {p}: cannot write: permission denied")
    check_output_dir(folder, what=f"{what} {p}: folder")
    return p


@contextmanager
def staged_dir(out: str | Path) -> Iterator[Path]:
    """Yield a temporary folder; on success its files move into ``out`` (created, existing
    files of the same name replaced), on any error it is deleted and ``out`` is untouched."""
    out = check_output_dir(out)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name or 'out'}.", suffix=".tmp",
                                dir=_existing_ancestor(out)))
    try:
        yield tmp
        out.mkdir(parents=True, exist_ok=True)
        for src in sorted(tmp.rglob("*")):
            if src.is_file():
                dst = out / src.relative_to(tmp)
                dst.parent.mkdir(parents=True, exist_ok=True)
                os.replace(src, dst)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
