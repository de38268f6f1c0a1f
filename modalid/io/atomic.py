"""Atomic output files and folders that never overwrite an input.

Every writer of :mod:`modalid` writes to a temporary file in the folder of the target and
renames it over the target with :func:`os.replace` only once the content is complete, so a
crash or an error leaves either the old file or the new one, never half a file. A target that
is one of the inputs of the computation (same resolved path, or the same file through a hard
link) is refused with :class:`~modalid.errors.OutputPathError` before anything is written.

Whole output folders (:func:`atomic_directory`) are built in a hidden sibling and swapped in.
On Linux the swap is one ``renameat2(RENAME_EXCHANGE)`` system call (through ``ctypes``, glibc
2.28 or later): the old folder and the new one trade names atomically, so the output folder
exists, holding either the old or the new content, at every instant, a SIGKILL included.
Where that call is missing (other systems, old C libraries, file systems that refuse it) the
swap is two renames, the old folder aside and then the new one in; a kill between them leaves
the old folder under its hidden name, and the next write of the same output renames it back
before anything else (so a reader may meet a moment without the folder, never a lost one).

A folder is replaced only when this module made it: every folder it builds holds a marker
file ``.modalid-output``, and an existing folder without it is refused unless it is empty, so
``-o ~/Documents`` by mistake never deletes a folder of the user's (one made by a version
without the marker must be removed by hand once).

Temporaries are named ``.<name>.<pid>.<12 hex>.tmp`` (being written) and ``.<name>.<pid>.<12
hex>.old`` (the previous folder, being removed), beside ``<name>``. A run killed part-way
leaves them behind; the next write of the same output removes those of its own naming whose
process ``<pid>`` is no longer running (a live process's are never touched). Two machines
sharing a folder through a network file system may see each other's process ids as dead:
do not write one output from two machines at once.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import os
import re
import secrets
import shutil
import sys
from collections.abc import Callable, Iterable, Iterator
from functools import cache
from pathlib import Path

from modalid.errors import OutputPathError

__all__ = ["MARKER", "atomic_directory", "atomic_output", "atomic_write", "atomic_write_bytes",
           "atomic_write_text", "check_output_folder", "check_output_path",
           "clean_stale_temporaries"]

_AT_FDCWD = -100  # renameat2: paths relative to the working folder
_RENAME_EXCHANGE = 2  # renameat2 flag: swap the two names atomically
_TOKEN_HEX = 12
MARKER = ".modalid-output"
"""Name of the file that marks a folder as an output of :func:`atomic_directory`."""
_MARKER_TEXT = ("This folder was written by modalid / hexvib and is replaced whole by the next "
                "run that writes it.\n")


def check_output_path(path: str | Path, inputs: Iterable[str | Path] = ()) -> Path:
    """The output ``path`` if it may be written, else OutputPathError.

    Parameters
    ----------
    path : str or Path
        The file to write.
    inputs : iterable of str or Path
        Files that must not be overwritten (the inputs of the computation).

    Raises
    ------
    OutputPathError
        If ``path`` is one of ``inputs`` (compared by resolved path and, for existing files,
        by :func:`os.path.samefile`), is a folder, or its folder does not exist.
    """
    target = Path(path)
    if target.is_dir():
        raise OutputPathError(f"{target}: is a folder, not a file")
    if not target.parent.is_dir():
        raise OutputPathError(f"{target}: folder {target.parent} does not exist")
    resolved = target.resolve()
    for item in inputs:
        candidate = Path(item)
        same = candidate.resolve() == resolved
        if not same and target.exists() and candidate.exists():
            same = os.path.samefile(candidate, target)
        if same:
            raise OutputPathError(f"{target}: refusing to overwrite the input file {candidate}")
    return target


def _temporary_name(target: Path, kind: str) -> Path:
    """``.<name>.<pid>.<12 hex>.<kind>`` beside ``target``."""
    token = secrets.token_hex(_TOKEN_HEX // 2)
    return target.with_name(f".{target.name}.{os.getpid()}.{token}.{kind}")


def _new_temporary(target: Path) -> Path:
    """An empty, new file beside ``target`` (mode 0666 less the umask)."""
    while True:
        candidate = _temporary_name(target, "tmp")
        try:
            fd = os.open(candidate, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:
            continue
        except OSError as err:
            raise OutputPathError(f"{target}: cannot create a file in its folder: {err}") from err
        os.close(fd)
        return candidate


def _is_running(pid: int) -> bool:
    """Whether process ``pid`` exists (a process of another user counts as running)."""
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except OSError:  # no such call (Windows without the process): keep its files
        return True
    return True


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)


def clean_stale_temporaries(path: str | Path) -> list[Path]:
    """Remove temporaries of ``path`` left by killed runs; restore a folder left aside.

    Only names of this module's scheme (``.<name>.<pid>.<12 hex>.tmp`` / ``.old``, and the
    ``.<name>.<pid>.old`` of earlier versions) are considered, and only those whose process is
    no longer running. When ``path`` itself is missing and a stale ``.old`` folder is there (a
    two-rename swap killed between its renames), the newest such folder is renamed back to
    ``path`` first.

    Parameters
    ----------
    path : str or Path
        The output file or folder whose temporaries to clean.

    Returns
    -------
    list of Path
        The temporaries removed (or restored).
    """
    target = Path(path)
    pattern = re.compile(rf"\.{re.escape(target.name)}\.(\d+)(?:\.[0-9a-f]{{{_TOKEN_HEX}}})?"
                         r"\.(tmp|old)$")
    try:
        entries = [entry for entry in os.scandir(target.parent)
                   if entry.name.startswith(f".{target.name}.")]
    except OSError:
        return []
    stale = []
    for entry in entries:
        match = pattern.fullmatch(entry.name)
        if match and not _is_running(int(match.group(1))):
            stale.append((match.group(2), Path(entry.path)))
    handled = []
    olds = sorted((p for kind, p in stale if kind == "old" and p.is_dir()),
                  key=lambda p: p.stat().st_mtime)
    if olds and not os.path.lexists(target):
        with contextlib.suppress(OSError):
            os.rename(olds[-1], target)
            handled.append(olds[-1])
    for _, leftover in stale:
        if leftover not in handled:
            _remove(leftover)
            handled.append(leftover)
    return handled


@contextlib.contextmanager
def atomic_output(path: str | Path, *, inputs: Iterable[str | Path] = ()) -> Iterator[Path]:
    """Context manager yielding an empty temporary file that replaces ``path`` on success.

    Parameters
    ----------
    path : str or Path
        Final output file.
    inputs : iterable of str or Path
        Files that must not be overwritten; see :func:`check_output_path`.

    Yields
    ------
    Path
        A new empty file in the same folder as ``path``. Write it completely inside the
        ``with`` block; it is renamed over ``path`` when the block ends without an exception
        and removed otherwise.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> with atomic_output(folder / "out.txt") as tmp:
    ...     _ = tmp.write_text("done")
    >>> (folder / "out.txt").read_text()
    'done'
    """
    target = check_output_path(path, inputs)
    clean_stale_temporaries(target)
    temporary = _new_temporary(target)
    try:
        yield temporary
        with open(temporary, "rb+") as handle:
            os.fsync(handle.fileno())
        os.replace(temporary, target)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise


def atomic_write(
    path: str | Path,
    writer: Callable[[Path], object],
    *,
    inputs: Iterable[str | Path] = (),
) -> Path:
    """Write ``path`` atomically: ``writer(temporary_path)``, then rename.

    Parameters
    ----------
    path : str or Path
        Final output file.
    writer : callable
        Called with the path of an empty temporary file in the same folder; it must write
        the complete content there (it may open the file by name, append, close).
    inputs : iterable of str or Path
        Files that must not be overwritten.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    OutputPathError
        If ``path`` is an input, a folder, or in a missing folder. Whatever ``writer``
        raises propagates and leaves ``path`` untouched.
    """
    with atomic_output(path, inputs=inputs) as temporary:
        writer(temporary)
    return Path(path)


def atomic_write_text(
    path: str | Path,
    text: str,
    *,
    inputs: Iterable[str | Path] = (),
    encoding: str = "utf-8",
) -> Path:
    """Write ``text`` to ``path`` atomically (``\\n`` line ends, whatever the platform)."""
    def write(temporary: Path) -> None:
        with open(temporary, "w", encoding=encoding, newline="\n") as handle:
            handle.write(text)

    return atomic_write(path, write, inputs=inputs)


def atomic_write_bytes(
    path: str | Path, data: bytes, *, inputs: Iterable[str | Path] = ()
) -> Path:
    """Write ``data`` to ``path`` atomically."""
    return atomic_write(path, lambda temporary: temporary.write_bytes(data), inputs=inputs)


@cache
def _renameat2() -> Callable[..., int] | None:
    """The C library's ``renameat2``, or None where there is none."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        function = ctypes.CDLL(None, use_errno=True).renameat2
    except (AttributeError, OSError):
        return None
    function.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                         ctypes.c_uint]
    function.restype = ctypes.c_int
    return function  # type: ignore[no-any-return]


def _exchange(first: Path, second: Path) -> bool:
    """Swap the names of two existing folders atomically; False where the system cannot."""
    function = _renameat2()
    if function is None:
        return False
    if function(_AT_FDCWD, os.fsencode(first), _AT_FDCWD, os.fsencode(second),
                _RENAME_EXCHANGE) == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(code, os.strerror(code), str(first), None, str(second))


def _swap_in(temporary: Path, target: Path) -> None:
    """Put the finished folder ``temporary`` at ``target``; remove the folder it replaces."""
    if not os.path.lexists(target):
        os.rename(temporary, target)
        return
    if _exchange(temporary, target):
        old = temporary.with_suffix(".old")
        os.rename(temporary, old)  # ``temporary`` now holds the previous folder
    else:
        old = temporary.with_suffix(".old")
        os.rename(target, old)
        os.rename(temporary, target)
    shutil.rmtree(old, ignore_errors=True)


def check_output_folder(path: str | Path, inputs: Iterable[str | Path] = ()) -> Path:
    """The resolved output folder ``path`` if :func:`atomic_directory` may replace it.

    Commands call it before a long computation, so that a folder that will be refused is
    refused at once; :func:`atomic_directory` checks again when it starts.

    Raises
    ------
    OutputPathError
        If ``path`` is, or holds, one of ``inputs``, ``path`` or a folder above it is a file,
        or ``path`` is a non-empty folder without the :data:`MARKER` file.
    """
    target = Path(path).resolve()
    for item in inputs:
        resolved = Path(item).resolve()
        if resolved == target or target in resolved.parents:
            raise OutputPathError(f"{target}: output folder would replace the input {resolved}")
    for candidate in (target, *target.parents):
        if os.path.lexists(candidate) and not candidate.is_dir():
            where = "is" if candidate == target else f"lies under {candidate}, which is"
            raise OutputPathError(
                f"{target}: output folder {where} a file; refusing to replace it")
        if candidate.is_dir():
            break
    if target.is_dir() and not (target / MARKER).is_file() and any(target.iterdir()):
        raise OutputPathError(
            f"{target}: output folder exists and was not written by modalid / hexvib (no "
            f"{MARKER} file in it); refusing to replace it: choose a new or empty folder, or "
            "remove it first")
    return target


@contextlib.contextmanager
def atomic_directory(path: str | Path, *, inputs: Iterable[str | Path] = ()) -> Iterator[Path]:
    """Build a whole output folder in a temporary sibling, then swap it into place.

    Yields the temporary folder (``.<name>.<pid>.<hex>.tmp``, mode 0777 less the umask, holding
    the :data:`MARKER` file); on normal exit it takes the place of ``path`` atomically (see the
    module docstring) and the folder it replaces is removed. On an exception the temporary
    folder is removed and ``path`` is left as it was, so a report folder is never
    half-written. Temporaries of earlier, killed runs are cleaned first
    (:func:`clean_stale_temporaries`).

    Raises
    ------
    OutputPathError
        If ``path`` is, or holds, one of ``inputs``, ``path`` or a folder above it is a file,
        or ``path`` is a non-empty folder without the :data:`MARKER` file (nothing is moved
        then).
    """
    target = check_output_folder(path, inputs)
    target.parent.mkdir(parents=True, exist_ok=True)
    clean_stale_temporaries(target)
    while True:
        temporary = _temporary_name(target, "tmp")
        try:
            os.mkdir(temporary)
            break
        except FileExistsError:
            continue
    try:
        (temporary / MARKER).write_text(_MARKER_TEXT, encoding="utf-8")
        yield temporary
    except BaseException:
        shutil.rmtree(temporary, ignore_errors=True)
        raise
    _swap_in(temporary, target)
