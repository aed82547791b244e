"""Output files and folders written all at once: a temporary sibling, then a rename.

``mkstemp``/``mkdtemp`` create private (0600/0700) entries; :func:`publish` gives them the
permissions the umask gives a new file or folder before renaming them into place.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from bbmujoco.errors import OutputPathError


def probe_folder(folder: Path) -> None:
    """Check that a new file can be written in ``folder`` by creating and removing one.

    ``os.access`` says yes for root almost anywhere, and for folders such as ``/proc`` that
    accept no new file; only trying tells.

    Raises
    ------
    OutputPathError
        If the folder is missing or takes no new file.
    """
    if not folder.is_dir():
        raise OutputPathError(f"output folder {str(folder)!r} does not exist")
    try:
        fd, name = tempfile.mkstemp(dir=folder, prefix=".bbmujoco-probe-")
    except OSError as exc:
        raise OutputPathError(
            f"output folder {str(folder)!r} takes no new file ({exc.strerror})"
        ) from None
    os.close(fd)
    os.unlink(name)


def check_output_file(path: str | Path) -> Path:
    """Check, before any work, that the file ``path`` can be written; return it as a Path.

    Raises
    ------
    OutputPathError
        If ``path`` is a folder, or its folder is missing or takes no new file.
    """
    p = Path(path)
    if p.is_dir():
        raise OutputPathError(f"output path {str(p)!r} is a folder; give a file name")
    probe_folder(p.parent)
    return p


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def publish(tmp: Path, final: Path) -> None:
    """Rename ``tmp`` to ``final`` with the permissions the umask gives new entries."""
    mode = (0o777 if tmp.is_dir() else 0o666) & ~_umask()
    os.chmod(tmp, mode)
    os.replace(tmp, final)


@contextlib.contextmanager
def atomic_file(final: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``final``; on success it becomes ``final``, else vanishes."""
    final = Path(final)
    fd, name = tempfile.mkstemp(dir=final.parent, prefix=f".{final.name}.", suffix=final.suffix)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        publish(tmp, final)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


@contextlib.contextmanager
def atomic_folder(final: Path) -> Iterator[Path]:
    """Yield a temporary folder beside ``final``; on success it replaces ``final`` whole.

    An existing ``final`` is moved aside first and deleted only once the new folder is in
    place, so a failure at any point leaves the old one intact.
    """
    tmp = Path(tempfile.mkdtemp(dir=final.parent, prefix=f".{final.name}."))
    old = None
    try:
        yield tmp
        if final.exists():
            old = Path(tempfile.mkdtemp(dir=final.parent, prefix=f".{final.name}.old."))
            os.replace(final, old / final.name)
        publish(tmp, final)
    except BaseException:
        if old is not None and (old / final.name).exists():
            os.replace(old / final.name, final)  # put the earlier folder back
            shutil.rmtree(old)
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if old is not None:
        shutil.rmtree(old)
