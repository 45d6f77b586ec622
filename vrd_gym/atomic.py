"""Files and folders that appear whole or not at all, and output paths checked before a run.

Every result the project writes (a results folder, a report, a figure, a cache file) is written
under a temporary name in its own directory and renamed into place at the end (``os.replace``
for a file, a rename for a folder), so that an interrupted run or a concurrent reader never
sees half of it. The checks (:func:`check_writable_file`, :func:`check_writable_folder`) say
before a long run that its output cannot be written, naming the option.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

__all__ = [
    "atomic_folder",
    "atomic_path",
    "atomic_write_text",
    "check_writable_file",
    "check_writable_folder",
]


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _writable_dir(folder: Path, what: str) -> None:
    """ValueError unless ``folder`` exists (or can be made) and a file can be created in it."""
    for above in (folder, *folder.parents):
        if above.exists():
            if not above.is_dir():
                raise ValueError(f"{what}: {above} is a file, not a folder")
            break
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(f"{what}: cannot create the folder {folder} ({exc.strerror or exc})") \
            from None
    if not folder.is_dir():
        raise ValueError(f"{what}: {folder} is not a folder")
    try:
        fd, probe = tempfile.mkstemp(prefix=".write-check-", dir=folder)
    except OSError as exc:
        raise ValueError(f"{what}: cannot write in {folder} ({exc.strerror or exc})") from None
    os.close(fd)
    os.unlink(probe)


def check_writable_file(path: str | Path, what: str) -> Path:
    """``path`` as a Path if a file can be written there (its folder is made if missing);
    ValueError naming ``what`` (the option) otherwise. Nothing is left behind but the folder."""
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"{what}: {p} is a folder, not a file")
    _writable_dir(p.parent if str(p.parent) else Path("."), what)
    return p


def check_writable_folder(path: str | Path, what: str) -> Path:
    """``path`` as a Path if a results folder can be written there (it is made in its parent
    at the end, see :func:`atomic_folder`); ValueError naming ``what`` otherwise."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ValueError(f"{what}: {p} exists and is not a folder")
    _writable_dir(p.parent if str(p.parent) else Path("."), what)
    if p.is_dir() and not os.access(p, os.W_OK | os.X_OK):
        raise ValueError(f"{what}: cannot replace the folder {p} (no write permission)")
    return p


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary file name beside ``path`` to write to; renamed to ``path`` when the block
    ends without an exception, removed when it raises (``path`` is then left as it was)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{p.stem}-", suffix=p.suffix, dir=p.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        # (the temporary file is private; the result gets the mode of any new file)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, p)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (a reader sees the old file or the new one)."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)


@contextlib.contextmanager
def atomic_folder(path: str | Path) -> Iterator[Path]:
    """A temporary folder beside ``path`` to fill; it becomes ``path`` when the block ends
    without an exception (a folder already there is replaced), and is removed when it raises
    (KeyboardInterrupt included): ``path`` is then left as it was.

    The swap is two renames in the same directory: the old folder aside, the new one in; the
    old one is deleted afterwards.
    """
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{p.name}-", suffix=".partial", dir=p.parent))
    try:
        yield tmp
        os.chmod(tmp, 0o777 & ~_umask())
        old = None
        if p.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{p.name}-", suffix=".old", dir=p.parent))
            os.rmdir(old)
            os.rename(p, old)
        try:
            os.rename(tmp, p)
        except BaseException:
            if old is not None:
                os.rename(old, p)
            raise
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
