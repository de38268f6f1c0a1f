"""Report figures rendered to PNG / SVG bytes, in worker processes, lines cut to the pixels.

Every speed trick of the reports' figures is here and nowhere else:

1. **Worker processes.** A figure is described by a picklable specification: a module-level
   plotting function and its arguments (result objects or arrays). :class:`FigureRenderer`
   renders the specifications in a :class:`concurrent.futures.ProcessPoolExecutor` with the
   ``forkserver`` context (``spawn`` where there is none): the workers fork from a fresh
   interpreter that imported numpy and matplotlib once, never from the caller (a fork would
   copy its threads and matplotlib state half-way). The calling process goes on computing
   or writing data files meanwhile, and a report's figures render side by side on the
   machine's cores. ``workers=0`` renders in the calling process, one figure at a time: the
   reference path, which tests compare the parallel path with
   (:attr:`RenderedFigure.content`).
2. **Identical specifications are rendered once** (the pod-table figure appears in both
   reports): a specification is keyed by the SHA-256 of its pickled bytes.
3. **The layout solved once** (:func:`solve_layout_once`), not in each of the two draws
   ``savefig`` makes. The figures' layout engine itself, :class:`modalid.plot_layout.MarginLayout`
   (margins measured once per figure instead of the constrained layout's passes and solver),
   is the figures' own and applies wherever they are drawn.
4. **Lines cut to what the pixels show** (:func:`decimate_lines`): a line with many more
   points than its axes has pixel columns keeps, in each column, its first, lowest, highest
   and last point (all of them original points, in their order), so every peak and trough is
   drawn at its exact value and the segments between columns are the original ones.

5. **Minor ticks of log axes spanning many decades only at the decades**
   (:func:`thin_log_ticks`): beyond :data:`_MINOR_DECADES` decades, the eight minor ticks
   inside each decade (each a tick object with its lines and an empty label to lay out and
   draw) are dropped; every decade keeps a tick (a labelled major one, or a minor one where
   the major ticks skip decades).

6. **Colour meshes cut to the pixel columns** (:func:`decimate_meshes`): a ``pcolormesh``
   with many more columns than pixels (a spindle-speed map: 23,837 speeds on 600 px) keeps
   one quad per column with the largest value it covers.

The figure's content (:func:`figure_content`) is taken from the Figure as the plotting
function built it, before any of these steps; the same specification gives the same content
in either path.

Examples
--------
>>> from modalid.plot import plot_pod_table
>>> from modalid.podtable import PodTable
>>> with FigureRenderer(workers=0) as renderer:
...     pending = renderer.submit(plot_pod_table, PodTable.paper_table1(), dpi=50)
...     pending.image[:4]
b'\\x89PNG'

``pending`` goes where a Figure would: ``HtmlReport.figure(pending, caption, dpi=50)``.
"""

from __future__ import annotations

import contextvars
import copyreg
import hashlib
import io
import os
import pickle
import sys
import types
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass, field
from multiprocessing import get_all_start_methods, get_context
from multiprocessing.context import BaseContext
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray

from modalid.errors import SettingError

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["FigureRenderer", "RenderedFigure", "active_renderer", "decimate_lines",
           "decimate_meshes", "figure_content", "solve_layout_once", "thin_log_ticks"]

ImageFormat = Literal["png", "svg"]
_METADATA: Mapping[str, Mapping[str, None]] = types.MappingProxyType({
    "png": types.MappingProxyType({"Software": None}),
    "svg": types.MappingProxyType({"Date": None, "Creator": None}),
})
"""Image metadata per format: no software version, no date (identical input, identical bytes)."""

_SVG_SALT = "modalid-report"
_POINTS_PER_COLUMN = 4  # first, lowest, highest and last point of a pixel column
_MIN_POINTS = 2000  # lines shorter than this are drawn as they are
_MINOR_DECADES = 3.0  # log axes spanning more decades than this get no minor ticks


# -- pickling ----------------------------------------------------------------------------
def _mappingproxy(mapping: dict[Any, Any]) -> Mapping[Any, Any]:
    return types.MappingProxyType(mapping)


class _Pickler(pickle.Pickler):
    """Pickles the read-only mappings the data objects hold (``MappingProxyType``) as copies."""

    dispatch_table = copyreg.dispatch_table.copy()
    dispatch_table[types.MappingProxyType] = lambda m: (_mappingproxy, (dict(m),))


def _dumps(value: Any) -> bytes:
    buffer = io.BytesIO()
    _Pickler(buffer, protocol=pickle.HIGHEST_PROTOCOL).dump(value)
    return buffer.getvalue()


@dataclass(frozen=True, slots=True)
class _Spec:
    function: Callable[..., Figure]
    args: tuple[Any, ...]
    kwargs: tuple[tuple[str, Any], ...]
    format: ImageFormat
    dpi: float
    record: bool


# -- content -----------------------------------------------------------------------------
def _array_text(values: Any) -> str:
    array = np.ma.filled(np.ma.asarray(values, dtype=float), np.nan)
    return f"{array.shape}:{hashlib.sha256(np.ascontiguousarray(array).tobytes()).hexdigest()}"


def _axes_content(ax: Axes) -> list[Any]:
    items: list[Any] = [type(ax).__name__, ax.get_title("left"), ax.get_title(),
                        ax.get_title("right"), ax.get_xlabel(), ax.get_ylabel(),
                        ax.get_xscale(), ax.get_yscale()]
    if hasattr(ax, "get_zlabel"):
        items.append(ax.get_zlabel())
    else:
        items += [ax.get_xlim(), ax.get_ylim()]
    for line in ax.lines:
        data = line.get_data_3d() if hasattr(line, "get_data_3d") else line.get_data()
        items.append(("line", line.get_label(), [_array_text(d) for d in data],
                      str(line.get_color()), line.get_linestyle(), line.get_linewidth(),
                      str(line.get_marker()), line.get_markersize()))
    for collection in ax.collections:
        items.append(("collection", type(collection).__name__, collection.get_label(),
                      _array_text(collection.get_offsets()),
                      # a mesh's quads by their vertex grid (one array, not a path each)
                      [_array_text(collection.get_coordinates())]
                      if hasattr(collection, "get_coordinates")
                      else [_array_text(p.vertices) for p in collection.get_paths()],
                      None if collection.get_array() is None
                      else _array_text(collection.get_array()),
                      _array_text(collection.get_facecolor()),
                      _array_text(collection.get_edgecolor())))
    for patch in ax.patches:
        items.append(("patch", type(patch).__name__, _array_text(patch.get_path().vertices),
                      _array_text(patch.get_patch_transform().get_matrix())))
    for text in ax.texts:
        items.append(("text", text.get_text(), tuple(map(float, text.get_position()))))
    for image in ax.images:
        items.append(("image", _array_text(image.get_array())))
    legend = ax.get_legend()
    if legend is not None:
        items.append(("legend", legend.get_title().get_text(),
                      [t.get_text() for t in legend.get_texts()]))
    return items


def figure_content(fig: Figure) -> str:
    """What a figure shows, as a digest: data, axes, labels, legends, texts; not the layout.

    Parameters
    ----------
    fig : matplotlib.figure.Figure

    Returns
    -------
    str
        SHA-256 (hex) of a canonical description: per axes its type, titles, axis labels,
        scales and limits, every line's data, style and label, every collection's offsets,
        paths, values and colours, every patch, text and image, and the legend entries;
        the figure's title and legends. Two figures with the same digest show the same
        things, wherever each element is placed on the page.
    """
    items: list[Any] = [fig.get_size_inches().tolist(), fig.get_suptitle()]
    items += [(legend.get_title().get_text(), [t.get_text() for t in legend.get_texts()])
              for legend in fig.legends]
    items += [_axes_content(ax) for ax in fig.axes]
    return hashlib.sha256(repr(items).encode("utf-8")).hexdigest()


# -- decimation --------------------------------------------------------------------------
def _column_count(ax: Axes) -> int:
    """Pixel columns the axes can span at most: its share of the figure width [px]."""
    fig = ax.figure
    width = float(fig.get_size_inches()[0] * fig.dpi)
    spec = ax.get_subplotspec() if hasattr(ax, "get_subplotspec") else None
    if spec is None:
        return max(int(np.ceil(width)), 1)
    grid = spec.get_gridspec()
    ratios = np.asarray(grid.get_width_ratios() or [1.0] * grid.ncols, dtype=float)
    share = float(ratios[spec.colspan.start:spec.colspan.stop].sum() / ratios.sum())
    return max(int(np.ceil(width * share)), 1)


def _decimated_indices(t: NDArray[np.float64], y: NDArray[np.float64], n_columns: int
                       ) -> NDArray[np.intp]:
    """Indices of the first, lowest, highest and last finite point of each column, in order;
    NaN points (gaps) are kept as single separators between runs."""
    finite = np.isfinite(t) & np.isfinite(y)
    span = float(np.ptp(t[finite])) if finite.any() else 0.0
    if span == 0.0:
        return np.arange(t.size)
    low = float(np.min(t[finite]))
    column = np.where(finite, np.floor((t - low) / span * n_columns), -1.0)
    column = np.minimum(column, n_columns - 1).astype(np.intp)
    # a new group starts where the column changes or a gap starts / ends
    starts = np.flatnonzero(np.r_[True, (column[1:] != column[:-1])
                                  | (finite[1:] != finite[:-1])])
    ends = np.r_[starts[1:], t.size]
    keep = np.zeros(t.size, dtype=bool)
    keep[starts] = True
    keep[ends - 1] = True
    groups = np.repeat(np.arange(starts.size), ends - starts)
    masked = np.where(finite, y, np.nan)
    order = np.lexsort((masked, groups))  # by group, then by value (NaN last)
    first_in_group = np.searchsorted(groups[order], np.arange(starts.size))
    keep[order[first_in_group]] = True  # lowest of each group
    counts = np.bincount(groups[finite], minlength=starts.size)
    has_finite = counts > 0
    highest = order[(first_in_group + np.maximum(counts, 1) - 1)[has_finite]]
    keep[highest] = True
    return np.flatnonzero(keep)


def decimate_lines(fig: Figure, *, min_points: int = _MIN_POINTS) -> int:
    """Cut the long lines of a figure's 2-D axes to what its pixel columns can show.

    A line without markers, with at least ``min_points`` points and a monotonic x (in the
    axis' own scale, log or linear), keeps in each pixel column of its axes its first,
    lowest, highest and last point (original points, original order; NaN gaps stay gaps).
    The axes' widest possible extent in pixels is used (its grid cell's share of the figure
    width), so a column of the final layout never holds two columns' worth of data.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        Changed in place.
    min_points : int
        Lines shorter than this are left alone.

    Returns
    -------
    int
        Points removed.
    """
    removed = 0
    for ax in fig.axes:
        if hasattr(ax, "get_zlim"):
            continue  # 3-D axes: no pixel columns in data space
        n_columns = _column_count(ax)
        transform = ax.xaxis.get_transform()
        for line in ax.lines:
            x = np.asarray(line.get_xdata(orig=True), dtype=float)
            y = np.asarray(line.get_ydata(orig=True), dtype=float)
            if (x.size < max(min_points, _POINTS_PER_COLUMN * n_columns) or x.shape != y.shape
                    or line.get_marker() not in ("None", "", " ", None)):
                continue
            t = transform.transform(x)
            steps = np.diff(t[np.isfinite(t)])
            if not (np.all(steps >= 0) or np.all(steps <= 0)):
                continue
            index = _decimated_indices(t, y, n_columns)
            removed += x.size - index.size
            line.set_data(x[index], y[index])
    return removed


def thin_log_ticks(fig: Figure, *, decades: float = _MINOR_DECADES) -> int:
    """Minor ticks only at the decades on logarithmic axes spanning more than ``decades``.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        Changed in place (the figure's content, :func:`figure_content`, is not).
    decades : float
        Span of the view limits above which the minor ticks inside the decades go.

    Returns
    -------
    int
        Axes (x or y) thinned.
    """
    from matplotlib.ticker import LogLocator, NullFormatter

    thinned = 0
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            if axis.get_scale() != "log":
                continue
            low, high = sorted(axis.get_view_interval())
            if low > 0 and np.log10(high / low) > decades:
                # a tick at every decade: enough ticks allowed that none is skipped
                axis.set_minor_locator(LogLocator(subs=(1.0,), numticks=1000))
                axis.set_minor_formatter(NullFormatter())
                thinned += 1
    return thinned


def _mesh_columns(mesh: Any, n_columns: int, transform: Any) -> tuple[NDArray[np.float64],
                                                                      Any] | None:
    """Coordinates and values of a rectilinear flat-shaded mesh with its quads merged by
    pixel column (each merged quad keeps the largest value of the quads it covers), or None
    where the mesh is not such a mesh or has no more quads than columns to spare."""
    coordinates = np.asarray(mesh.get_coordinates(), dtype=float)
    values = mesh.get_array()
    if values is None or coordinates.ndim != 3 or values.ndim != 2 \
            or values.shape != (coordinates.shape[0] - 1, coordinates.shape[1] - 1):
        return None
    x = coordinates[0, :, 0]
    t = transform.transform(x)
    if (values.shape[1] < _POINTS_PER_COLUMN * n_columns
            or not np.array_equal(coordinates[:, :, 0], np.broadcast_to(x, coordinates.shape[:2]))
            or not np.all(np.isfinite(t)) or not np.all(np.diff(t) > 0)):
        return None
    column = np.minimum(np.floor((t[:-1] - t[0]) / (t[-1] - t[0]) * n_columns),
                        n_columns - 1)
    starts = np.flatnonzero(np.r_[True, column[1:] != column[:-1]])
    edges = np.r_[starts, x.size - 1]
    mask = np.ma.getmaskarray(values)
    filled = np.where(mask, -np.inf, np.ma.getdata(values).astype(float))
    largest = np.maximum.reduceat(filled, starts, axis=1)
    empty = np.add.reduceat(~mask, starts, axis=1) == 0
    return coordinates[:, edges], np.ma.masked_array(largest, mask=empty)


def decimate_meshes(fig: Figure) -> int:
    """Merge the quads of colour meshes with many more columns than their axes has pixels.

    A flat-shaded rectilinear ``pcolormesh`` of a 2-D axes with at least four quads per
    pixel column keeps one quad per column, spanning the original quads' edges, with the
    largest of their values (masked where all of them are): a resonance narrower than a
    pixel keeps its colour, as a decimated line keeps its peaks.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        Changed in place.

    Returns
    -------
    int
        Quads removed.
    """
    from matplotlib.collections import QuadMesh

    removed = 0
    for ax in fig.axes:
        if hasattr(ax, "get_zlim"):
            continue
        for mesh in ax.collections:
            if not isinstance(mesh, QuadMesh):
                continue
            merged = _mesh_columns(mesh, _column_count(ax), ax.xaxis.get_transform())
            if merged is None:
                continue
            coordinates, values = merged
            removed += mesh.get_array().size - values.size
            # the mesh's vertices have no public setter; the array is set after them so
            # that its shape check sees the merged grid
            mesh._coordinates = coordinates
            mesh.set_array(values)
    return removed


# -- rendering ---------------------------------------------------------------------------
def solve_layout_once(fig: Figure) -> None:
    """Run the figure's layout engine once, keep the positions it found, drop the engine.

    ``savefig`` on a figure with a layout engine draws twice (a draw without output, so that
    the layout sees the text sizes, then the real one), and a constrained layout is solved
    in each, in two passes over every axes' ticks and labels. Solved once here at the output
    resolution, the same positions serve the single draw ``savefig`` then makes.
    """
    from matplotlib import rc_context

    engine = fig.get_layout_engine()
    if engine is None:
        return
    engine.execute(fig)
    with rc_context({"figure.autolayout": False, "figure.constrained_layout.use": False}):
        fig.set_layout_engine(None)


def _render(spec: _Spec) -> tuple[bytes, str | None]:
    fig = spec.function(*spec.args, **dict(spec.kwargs))
    content = figure_content(fig) if spec.record else None
    fig.set_dpi(spec.dpi)
    decimate_lines(fig)
    decimate_meshes(fig)
    thin_log_ticks(fig)
    solve_layout_once(fig)
    from matplotlib import rc_context

    buffer = io.BytesIO()
    with rc_context({"svg.hashsalt": _SVG_SALT}):  # SVG element ids: the same on every run
        fig.savefig(buffer, format=spec.format, dpi=spec.dpi,
                    metadata=dict(_METADATA[spec.format]))
    return buffer.getvalue(), content


def _render_pickled(payload: bytes) -> tuple[bytes, str | None]:
    return _render(pickle.loads(payload))


_PRELOAD = ("numpy", "matplotlib.figure", "matplotlib.backends.backend_agg", "modalid.plot",
            "modalid.report.render")
"""Modules the fork server imports once; every worker forked from it starts with them."""


def _context(preload: Sequence[str]) -> BaseContext:
    """'forkserver' where the platform has it (a fresh interpreter that imports
    :data:`_PRELOAD` and ``preload`` once and forks the workers from itself), else 'spawn'.
    The preload list is multiprocessing's, for the fork server it starts first."""
    if "forkserver" not in get_all_start_methods():
        return get_context("spawn")
    context = get_context("forkserver")
    context.set_forkserver_preload([*_PRELOAD, *preload])
    return context


def _warm_up() -> None:
    """Load what the first figure would otherwise pay for: the Agg backend and the font."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(1.0, 1.0))
    fig.text(0.5, 0.5, "0")
    fig.savefig(io.BytesIO(), format="png", dpi=10)


@dataclass(eq=False)
class RenderedFigure:
    """A figure being rendered: stands in for the Figure where the report saves it.

    :meth:`savefig` accepts what :meth:`modalid.report.html.HtmlReport.figure` and a file
    writer pass to ``Figure.savefig``, waits for the image and writes its bytes.
    """

    name: str
    format: ImageFormat
    dpi: float
    _future: Future[tuple[bytes, str | None]] | None = field(default=None, repr=False)
    _spec: _Spec | None = field(default=None, repr=False)
    _result: tuple[bytes, str | None] | None = field(default=None, repr=False)

    def _get(self) -> tuple[bytes, str | None]:
        if self._result is None:
            if self._future is not None:
                self._result = self._future.result()
            else:
                assert self._spec is not None
                self._result = _render(self._spec)
        return self._result

    @property
    def image(self) -> bytes:
        """The rendered image (waits for it)."""
        return self._get()[0]

    @property
    def content(self) -> str | None:
        """:func:`figure_content` of the Figure as built (None unless the renderer records)."""
        return self._get()[1]

    def savefig(self, fname: str | Path | IO[bytes], *, format: str | None = None,
                dpi: float | None = None, metadata: Mapping[str, Any] | None = None,
                **kwargs: Any) -> None:
        """Write the image to a path or a binary file object.

        Raises
        ------
        ValueError
            ``format``, ``dpi`` or ``metadata`` differ from what the figure was rendered with,
            or other ``savefig`` options are given.
        """
        wanted = (format or self.format, float(dpi if dpi is not None else self.dpi))
        if (wanted != (self.format, float(self.dpi)) or kwargs
                or (metadata is not None and dict(metadata) != dict(_METADATA[self.format]))):
            raise ValueError(f"figure {self.name} was rendered as {self.format} at "
                             f"{self.dpi:g} dpi; asked for {wanted[0]} at {wanted[1]:g} dpi"
                             + (f" with {sorted(kwargs)}" if kwargs else ""))
        if isinstance(fname, str | os.PathLike):
            Path(fname).write_bytes(self.image)
        else:
            fname.write(self.image)


WORKERS_VARIABLE = "MODALID_FIGURE_WORKERS"
"""Environment variable setting the default number of worker processes (0: render in the
calling process)."""


def _default_workers() -> int:
    text = os.environ.get(WORKERS_VARIABLE, "").strip()
    if text:
        try:
            value = int(text)
        except ValueError:
            value = -1
        if value < 0:
            raise SettingError(f"{WORKERS_VARIABLE}={text!r}: expected a whole number >= 0 "
                               "(0 renders the figures in the calling process)")
        return value
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


_ACTIVE: contextvars.ContextVar[FigureRenderer | None] = contextvars.ContextVar(
    "modalid_figure_renderer", default=None)


class FigureRenderer:
    """Renders figure specifications, in worker processes or in the calling process.

    Parameters
    ----------
    workers : int, optional
        Worker processes; ``0`` renders in the calling process when an image is asked for
        (the reference path). Default: :data:`WORKERS_VARIABLE` when set, else the CPUs this
        process may run on.
    record : bool
        Also compute :func:`figure_content` of every figure (for tests).
    preload : sequence of str
        Modules holding the plotting functions, imported once by the fork server the
        workers start from (when this is the first renderer of the process).

    Notes
    -----
    Use it as a context manager: inside the ``with`` block it is the renderer
    :func:`active_renderer` returns, and the reports draw through it; leaving the block
    waits for the workers and stops them. Outside any block, reports render in the calling
    process. The workers are fresh interpreters that do not import the caller's main
    module, so plotting functions must live in an importable module.
    """

    def __init__(self, workers: int | None = None, *, record: bool = False,
                 preload: Sequence[str] = ()) -> None:
        if workers is None:
            workers = _default_workers()
        if workers < 0:
            raise ValueError(f"workers must be >= 0, got {workers}")
        self.workers = int(workers)
        self.record = bool(record)
        self.preload = tuple(preload)
        self._pool: ProcessPoolExecutor | None = None
        self._done: dict[str, RenderedFigure] = {}
        self._token: contextvars.Token[FigureRenderer | None] | None = None
        self.figures: list[RenderedFigure] = []
        """Every figure submitted, in order (a repeated specification appears again)."""

    def __enter__(self) -> FigureRenderer:
        if self.workers > 0 and self._pool is None:
            self._pool = ProcessPoolExecutor(self.workers, mp_context=_context(self.preload))
            # the pool starts one process per task while none is idle: these tasks start all
            # of them now, with the caller's main module out of sight, so that a worker does
            # not re-run a script that lacks an ``if __name__ == "__main__":`` guard
            main = sys.modules["__main__"]
            sys.modules["__main__"] = types.ModuleType("__main__")
            try:
                for _ in range(self.workers):
                    self._pool.submit(_warm_up)
            finally:
                sys.modules["__main__"] = main
        self._token = _ACTIVE.set(self)
        return self

    def __exit__(self, *exc: object) -> None:
        if self._token is not None:
            _ACTIVE.reset(self._token)
            self._token = None
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=exc[0] is not None)
            self._pool = None

    def submit(self, function: Callable[..., Figure], /, *args: Any,
               format: ImageFormat = "png", dpi: float = 100.0, **kwargs: Any
               ) -> RenderedFigure:
        """Start rendering ``function(*args, **kwargs)``; returns at once.

        Parameters
        ----------
        function : callable
            A module-level function returning a :class:`matplotlib.figure.Figure` (it is
            pickled by name); ``args`` and ``kwargs`` are pickled by value.
        format : {"png", "svg"}
            Image format.
        dpi : float
            Resolution [dots per inch].

        Returns
        -------
        RenderedFigure
        """
        if format not in _METADATA:
            raise ValueError(f"figure format must be 'png' or 'svg', got {format!r}")
        spec = _Spec(function, args, tuple(sorted(kwargs.items())), format, float(dpi),
                     self.record)
        name = getattr(function, "__qualname__", repr(function))
        if self._token is None and self._pool is None:
            return RenderedFigure(name, format, float(dpi), _spec=spec)  # outside a block
        payload = _dumps(spec)
        key = hashlib.sha256(payload).hexdigest()
        if key not in self._done:
            if self._pool is not None:
                pending = RenderedFigure(name, format, float(dpi),
                                         _future=self._pool.submit(_render_pickled, payload))
            else:
                pending = RenderedFigure(name, format, float(dpi), _spec=spec)
            self._done[key] = pending
        self.figures.append(self._done[key])
        return self._done[key]

    def __iter__(self) -> Iterator[RenderedFigure]:
        return iter(self.figures)


def active_renderer() -> FigureRenderer:
    """The renderer of the enclosing ``with FigureRenderer(...)`` block, else a serial one
    (which renders each figure when its image is asked for, and keeps nothing)."""
    current = _ACTIVE.get()
    return FigureRenderer(workers=0) if current is None else current
