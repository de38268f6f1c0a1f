"""Shared pieces of the ``modalid`` and ``hexvib`` command lines.

* :class:`CliParser`: an :class:`argparse.ArgumentParser` whose errors are one line,
  ``modalid: error: frf: argument --df: must be > 0 [Hz], got 'nan' (see 'modalid frf -h')``,
  exit code 2, and whose help shows every default (:class:`HelpFormatter`).
* Argument types (``type=`` of ``add_argument``) that refuse NaN, inf and out-of-range values
  with :class:`argparse.ArgumentTypeError`: :func:`real`, :func:`integer`,
  :func:`output_folder`.
* :func:`require_memory`: refuse an array size that cannot fit in memory, naming the size and
  the limit, before anything is allocated.
* :func:`one_line_warnings`: warnings and logged warnings shown as ``prog: warning: ...``.

The command-line modules use these; nothing else does.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import math
import os
import sys
import textwrap
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, NoReturn

__all__ = ["CliParser", "HelpFormatter", "integer", "memory_limit", "one_line_warnings",
           "output_folder", "real", "require_memory"]


class HelpFormatter(argparse.HelpFormatter):
    """Help that keeps line breaks and shows each option's default.

    Text is wrapped line by line, so a list (one method per line) stays a list. ``(default:
    X)`` is added to an option's help unless the help already says its default or the default
    is ``None`` / ``False`` (then the help says in words what happens without the option).
    """

    def _split_lines(self, text: str, width: int) -> list[str]:
        lines: list[str] = []
        for line in text.splitlines():
            indent = " " * (len(line) - len(line.lstrip()) + 2)
            lines.extend(textwrap.wrap(line, width, subsequent_indent=indent) or [""])
        return lines

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        return "\n".join(
            textwrap.fill(line, width, initial_indent=indent,
                          subsequent_indent=indent + " " * (len(line) - len(line.lstrip())))
            if line.strip() else "" for line in text.splitlines())

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if ("default" in text or default in (None, False, argparse.SUPPRESS)
                or not action.option_strings):
            return text
        if isinstance(default, list | tuple):
            shown = " ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in default)
        elif isinstance(default, float):
            shown = f"{default:g}"
        else:
            shown = str(default)
        return f"{text} (default: {shown.replace('%', '%%')})"


class CliParser(argparse.ArgumentParser):
    """Argument parser with one-line errors (exit 2) and :class:`HelpFormatter` help.

    Sub-parsers made by ``add_subparsers().add_parser`` are of this class too.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> NoReturn:
        """Print ``root: error: [command: ]message (see 'prog -h')`` on stderr, exit 2."""
        root, *command = self.prog.split()
        where = f"{' '.join(command)}: " if command else ""
        text = " ".join(message.split())
        self.exit(2, f"{root}: error: {where}{text} (see '{self.prog} -h')\n")


def _number(text: str, kind: Callable[[str], Any]) -> Any:
    try:
        return kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"must be {'an integer' if kind is int else 'a number'}, got {text!r}") from None


def real(*, low: float | None = None, high: float | None = None, low_open: bool = False,
         high_open: bool = False, unit: str = "") -> Callable[[str], float]:
    """An argparse type: a finite float within ``[low, high]`` (ends open on request).

    Parameters
    ----------
    low, high : float, optional
        Bounds (None: unbounded on that side).
    low_open, high_open : bool
        Exclude the bound itself (``> low`` / ``< high``).
    unit : str
        Unit named in the error message, e.g. ``"Hz"``.

    Returns
    -------
    callable
        ``parse(text) -> float`` raising :class:`argparse.ArgumentTypeError` for text that is
        not a number, NaN, inf or out of range.
    """
    suffix = f" [{unit}]" if unit else ""
    parts = []
    if low is not None:
        parts.append(f"{'>' if low_open else '>='} {low:g}")
    if high is not None:
        parts.append(f"{'<' if high_open else '<='} {high:g}")
    rule = f"a finite number{' ' + ' and '.join(parts) if parts else ''}{suffix}"

    def parse(text: str) -> float:
        value = float(_number(text, float))
        inside = math.isfinite(value)
        if inside and low is not None:
            inside = value > low if low_open else value >= low
        if inside and high is not None:
            inside = value < high if high_open else value <= high
        if not inside:
            raise argparse.ArgumentTypeError(f"must be {rule}, got {text!r}")
        return value

    return parse


def integer(*, low: int | None = None, high: int | None = None) -> Callable[[str], int]:
    """An argparse type: an integer within ``[low, high]`` (None: unbounded)."""
    parts = [f">= {low}"] if low is not None else []
    parts += [f"<= {high}"] if high is not None else []
    rule = f"an integer{' ' + ' and '.join(parts) if parts else ''}"

    def parse(text: str) -> int:
        value = int(_number(text, int))
        if (low is not None and value < low) or (high is not None and value > high):
            raise argparse.ArgumentTypeError(f"must be {rule}, got {text!r}")
        return value

    return parse


def output_folder(text: str) -> Path:
    """An argparse type: a folder to write into; refuses an existing file or a file on the way.

    Nothing is created or moved here; the command makes the folder when it writes.
    """
    path = Path(text)
    for candidate in (path, *path.parents):
        if candidate.exists() and not candidate.is_dir():
            what = "is" if candidate == path else f"lies under {candidate}, which is"
            raise argparse.ArgumentTypeError(
                f"{text} {what} a file, not a folder; refusing to replace it")
        if candidate.exists():
            break
    return path


def memory_limit() -> int:
    """Bytes a command may plan to allocate: half the memory the system reports available.

    Falls back to half the physical memory, and to 4 GiB where neither is reported; never
    more than half the process's address-space limit (``ulimit -v``, a batch job's cap) when
    one is set, since an allocation beyond it fails however much memory the machine has.
    """
    limit = 4 << 30
    for name in ("SC_AVPHYS_PAGES", "SC_PHYS_PAGES"):
        with contextlib.suppress(ValueError, OSError, AttributeError):
            pages = os.sysconf(name)
            if pages > 0:
                limit = int(pages * os.sysconf("SC_PAGE_SIZE") // 2)
                break
    with contextlib.suppress(ImportError, ValueError, OSError):
        import resource  # POSIX only

        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
        if soft != resource.RLIM_INFINITY and soft > 0:
            limit = min(limit, soft // 2)
    return limit


def _bytes(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB", "PB"):
        if n < 1000 or unit == "PB":
            return f"{n:.3g} {unit}"
        n /= 1000
    raise AssertionError("unreachable")


def require_memory(count: float, bytes_each: float, what: str,
                   error: Callable[[str], Exception]) -> None:
    """Raise ``error(message)`` if ``count`` items of ``bytes_each`` bytes cannot fit.

    Parameters
    ----------
    count : float
        Number of items (lines, speeds, grid points); may exceed any integer type.
    bytes_each : float
        Working memory per item [bytes], an upper estimate.
    what : str
        What is counted and which option sets it, e.g. ``"frequency lines (--n)"``.
    error : callable
        Exception class of the calling package, called with the message.
    """
    need = float(count) * float(bytes_each)
    limit = memory_limit()
    if need > limit:
        raise error(f"{count:.4g} {what} need about {_bytes(need)} of memory; the limit is "
                    f"{_bytes(limit)} (half of what this machine has available), so at most "
                    f"{int(limit // bytes_each):,d}")


class _PrefixedHandler(logging.Handler):
    """Logged warnings as ``prog: warning: message`` on the current stderr."""

    def __init__(self, prog: str) -> None:
        super().__init__(level=logging.WARNING)
        self.prog = prog

    def emit(self, record: logging.LogRecord) -> None:
        sys.stderr.write(f"{self.prog}: warning: {' '.join(record.getMessage().split())}\n")


@contextlib.contextmanager
def one_line_warnings(prog: str, loggers: tuple[str, ...] = ("modalid", "hexvib")
                      ) -> Iterator[None]:
    """Within the block, show every warning (and logged warning) as one prefixed line."""
    def show(message: Warning | str, category: type[Warning], *_: Any, **__: Any) -> None:
        sys.stderr.write(f"{prog}: warning: {' '.join(str(message).split())}\n")

    handler = _PrefixedHandler(prog)
    targets = [logging.getLogger(name) for name in loggers]
    saved = [(log, log.propagate) for log in targets]
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        warnings.showwarning = show
        for log in targets:
            log.addHandler(handler)
            log.propagate = False
        try:
            yield
        finally:
            for log, propagate in saved:
                log.removeHandler(handler)
                log.propagate = propagate
