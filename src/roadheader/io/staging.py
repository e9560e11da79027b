"""Atomic outputs: everything a command writes is staged beside its destination and put in place only when the
whole command has succeeded, so a failed, interrupted or killed run never leaves a half-written file.

- :class:`Outputs` is one command's transaction: its files and directories are staged under temporary names
  (``.NAME.PID.RANDOM.partial``) and renamed into place together at :meth:`Outputs.commit`; on any exception
  (including Ctrl-C and SIGTERM, which the CLI turns into an exception) they are removed.
- Staged names carry the process id, so that what a killed process (SIGKILL) left behind is recognised and
  removed by the next run that stages in the same directory.
- An output directory keeps a manifest (:data:`MANIFEST`) of what the last run put there; the next run into
  it removes the files of the last run that it did not write again (an old ``results.csv`` beside a new
  ``results.parquet``, figures after ``--no-figures``), and never touches files it did not write.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from pathlib import Path

from ..errors import InputError, RoadheaderError

#: The file in an output directory that lists what roadheader wrote there last.
MANIFEST = ".roadheader-outputs.json"
_SUFFIX = ".partial"


class OutputError(RoadheaderError):
    """An output could not be written (disk full, permissions, a file too large for the file system)."""


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale(directory: Path) -> list[Path]:
    """Remove the staged outputs (``.*.PID.*.partial``) of processes that no longer run; returns them."""
    removed = []
    try:
        entries = list(directory.iterdir())
    except OSError:
        return removed
    for entry in entries:
        name = entry.name
        if not (name.startswith(".") and name.endswith(_SUFFIX)):
            continue
        parts = name[: -len(_SUFFIX)].split(".")
        pid = next((int(p) for p in reversed(parts) if p.isdigit()), None)
        if pid is None or _alive(pid):
            continue
        with contextlib.suppress(OSError):
            shutil.rmtree(entry) if entry.is_dir() and not entry.is_symlink() else entry.unlink()
            removed.append(entry)
    return removed


def _check_file_destination(path: Path) -> None:
    if str(path).endswith(("/", os.sep)) or path.is_dir():
        raise InputError(f"{path}: is a directory; give a file name for the output")
    if not path.parent.is_dir():
        raise InputError(f"{path}: directory {path.parent} does not exist")


def _check_directory_destination(path: Path) -> None:
    if path.exists() and not path.is_dir():
        raise InputError(f"{path}: exists and is not a directory; give a directory for the outputs")
    parent = path.absolute().parent
    if not parent.is_dir():
        raise InputError(f"{path}: parent directory {parent} does not exist")


class Outputs:
    """One command's outputs, staged and committed together (module docstring).

    Use as a context manager: ``with Outputs() as out: tmp = out.file(dest); ...``; the outputs are put in
    place when the block ends without an exception, and removed otherwise.
    """

    def __init__(self):
        self._staged: list[tuple[Path, Path, bool]] = []  # (temporary, destination, is a directory)

    def _stage(self, dest: Path, directory: bool) -> Path:
        parent = dest.absolute().parent
        remove_stale(parent)
        prefix = f".{dest.name}.{os.getpid()}."
        try:
            if directory:
                tmp = Path(tempfile.mkdtemp(prefix=prefix, suffix=_SUFFIX, dir=parent))
            else:
                fd, name = tempfile.mkstemp(prefix=prefix, suffix=_SUFFIX, dir=parent)
                os.close(fd)
                tmp = Path(name)
                umask = os.umask(0)
                os.umask(umask)
                os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes the file private; the output gets the usual mode
        except OSError as exc:
            raise OutputError(f"{dest}: cannot create an output here: {exc.strerror or exc}") from None
        self._staged.append((tmp, dest, directory))
        return tmp

    def file(self, dest: str | Path) -> Path:
        """A temporary path that becomes ``dest`` (a file) at commit."""
        dest = Path(dest)
        _check_file_destination(dest)
        return self._stage(dest, directory=False)

    def directory(self, dest: str | Path) -> Path:
        """A temporary directory whose files go into ``dest`` (created if needed) at commit."""
        dest = Path(dest)
        _check_directory_destination(dest)
        return self._stage(dest, directory=True)

    def commit(self) -> None:
        try:
            for tmp, dest, directory in self._staged:
                if directory:
                    _commit_directory(tmp, dest)
                else:
                    os.replace(tmp, dest)
        except OSError as exc:
            raise OutputError(f"{exc.filename or 'output'}: cannot be written: {exc.strerror or exc}") from None
        finally:
            self.abort()

    def abort(self) -> None:
        for tmp, _, directory in self._staged:
            with contextlib.suppress(FileNotFoundError):
                shutil.rmtree(tmp) if directory else os.unlink(tmp)
        self._staged.clear()

    def __enter__(self) -> Outputs:
        return self

    def __exit__(self, kind, value, tb) -> None:
        if kind is None:
            self.commit()
        else:
            self.abort()


def _commit_directory(tmp: Path, dest: Path) -> None:
    dest.mkdir(exist_ok=True)
    written = sorted(item.name for item in tmp.iterdir())
    manifest = dest / MANIFEST
    try:
        previous = json.loads(manifest.read_text(encoding="utf-8")).get("files", [])
    except (OSError, ValueError, AttributeError):
        previous = []
    for item in tmp.iterdir():
        target = dest / item.name
        if target.is_dir() and not target.is_symlink():
            shutil.rmtree(target)
        os.replace(item, target)
    for name in set(previous) - set(written):
        if isinstance(name, str) and "/" not in name and name not in (MANIFEST, "", ".", ".."):
            with contextlib.suppress(OSError):
                stale = dest / name
                shutil.rmtree(stale) if stale.is_dir() and not stale.is_symlink() else stale.unlink()
    manifest.write_text(json.dumps({"files": written}, indent=1) + "\n", encoding="utf-8")

