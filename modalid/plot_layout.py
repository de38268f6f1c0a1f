"""The figures' layout: margins measured once from the drawn extents, set with ``subplots_adjust``.

Every figure of :mod:`modalid.plot`, :mod:`hexvib.plot`, :mod:`hexvib.plot_milling` and
:mod:`hexvib.report.figures` is made by :func:`new_figure`, whose layout engine
:class:`MarginLayout` places the grid of axes so that nothing drawn leaves the figure and no
axes covers another axes' tick labels, axis labels, title or legend: the guarantee of
matplotlib's constrained layout, at the cost of one measurement of each axes instead of the
constrained layout's repeated passes and solver.

How: each axes' tight bounding box (ticks, tick labels, axis labels, title, legends) is
measured once at the figure's resolution; per cell of the top-level grid (an axes with its
colorbar share one), the overhang of that box beyond the axes' frame gives the margins of the
outer cells and the gaps between neighbouring cells. Figure-level texts and legends
(``suptitle``, ``fig.legend(loc="outside ...")``) reserve their extent at the figure edge
they sit at. A small pad separates everything.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from matplotlib.layout_engine import LayoutEngine

if TYPE_CHECKING:
    from matplotlib.figure import Figure
    from matplotlib.transforms import Bbox

__all__ = ["MarginLayout", "new_figure"]

PAD_POINTS = 5.0
"""Space kept around and between the cells' extents and the figure edge [pt]."""


class MarginLayout(LayoutEngine):
    """Layout engine placing a figure's axes grid by margins measured once.

    Parameters
    ----------
    pad : float
        Space around every cell's extent and at the figure edges [pt].

    Notes
    -----
    Colorbars are made in the parent axes' grid cell (``make_axes_gridspec``), so they move
    with it; axes outside any grid (``fig.add_axes``) are left where they are.
    """

    _adjust_compatible = True
    _colorbar_gridspec = True

    def __init__(self, *, pad: float = PAD_POINTS, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._params = {"pad": float(pad)}

    def execute(self, fig: Figure) -> None:
        """Measure the extents once and set the subplot parameters of ``fig``."""
        params = fig_margins(fig, pad=self._params["pad"])
        if params:
            fig.subplots_adjust(**params)


def new_figure(figsize: tuple[float, float]) -> Figure:
    """A Figure of ``figsize`` [in] laid out by :class:`MarginLayout`."""
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, layout=MarginLayout())


def _cells(fig: Figure) -> tuple[tuple[int, int], dict[tuple[int, int, int, int],
                                                        list[Any]]] | None:
    """(nrows, ncols) of the top-level grid and its axes by cell (rows start, stop, columns
    start, stop); None when the figure has no axes in one grid."""
    grids, cells = set(), {}
    for ax in fig.axes:
        spec = ax.get_subplotspec() if hasattr(ax, "get_subplotspec") else None
        if spec is None or not ax.get_visible() or not ax.get_in_layout():
            continue
        top = spec.get_topmost_subplotspec()
        grids.add(top.get_gridspec())
        key = (top.rowspan.start, top.rowspan.stop, top.colspan.start, top.colspan.stop)
        cells.setdefault(key, []).append(ax)
    if len(grids) != 1:
        return None
    return grids.pop().get_geometry(), cells


def _union(boxes: list[Bbox]) -> Bbox:
    from matplotlib.transforms import Bbox

    return Bbox.union([b for b in boxes if b is not None and np.all(np.isfinite(b.bounds))])


def _figure_level_extents(fig: Figure, renderer: Any) -> list[Bbox]:
    """Window extents [px] of the figure's title, super-labels and legends, where drawn."""
    texts = [getattr(fig, name, None) for name in ("_suptitle", "_supxlabel", "_supylabel")]
    artists = [t for t in texts if t is not None and t.get_visible() and t.get_text()]
    artists += [legend for legend in fig.legends if legend.get_visible()]
    return [artist.get_window_extent(renderer) for artist in artists]


def fig_margins(fig: Figure, *, pad: float = PAD_POINTS) -> dict[str, float]:
    """Subplot parameters (``left``, ``right``, ``bottom``, ``top``, ``wspace``, ``hspace``)
    that fit every cell's measured extent and the figure-level artists into ``fig``.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    pad : float
        Space kept around extents [pt].

    Returns
    -------
    dict
        Empty when the figure has no axes grid, or the extents leave no room for the axes
        (the parameters are then left as they are).
    """
    found = _cells(fig)
    if found is None:
        return {}
    (nrows, ncols), cells = found
    renderer = fig._get_renderer()
    width, height = fig.bbox.width, fig.bbox.height
    pad_px = pad * fig.dpi / 72.0
    # overhang [px] of each cell's extent beyond its axes' frames: left, right, bottom, top
    over = {}
    for key, axes in cells.items():
        frame = _union([ax.get_position(original=False).transformed(fig.transFigure)
                        for ax in axes])
        extent = _union([frame] + [ax.get_tightbbox(renderer) for ax in axes])
        over[key] = (frame.x0 - extent.x0, extent.x1 - frame.x1,
                     frame.y0 - extent.y0, extent.y1 - frame.y1)
    edge = {"left": 0.0, "right": 0.0, "bottom": 0.0, "top": 0.0}
    for box in _figure_level_extents(fig, renderer):
        # the artist reserves its extent at the figure edge its centre is nearest to
        cx, cy = 0.5 * (box.x0 + box.x1) / width, 0.5 * (box.y0 + box.y1) / height
        side = min((cx, "left"), (1.0 - cx, "right"), (cy, "bottom"), (1.0 - cy, "top"))[1]
        reach = {"left": box.x1, "right": width - box.x0, "bottom": box.y1,
                 "top": height - box.y0}[side]
        edge[side] = max(edge[side], reach)
    left = max(v[0] for k, v in over.items() if k[2] == 0) + pad_px + edge["left"]
    right = max(v[1] for k, v in over.items() if k[3] == ncols) + pad_px + edge["right"]
    bottom = max(v[2] for k, v in over.items() if k[1] == nrows) + pad_px + edge["bottom"]
    top = max(v[3] for k, v in over.items() if k[0] == 0) + pad_px + edge["top"]
    # gaps between neighbouring columns / rows: what sticks out of both sides, plus a pad
    gap_x = max([over[a][1] + over[b][0] + pad_px for a in over for b in over
                 if a[3] == b[2]] or [0.0])
    gap_y = max([over[a][2] + over[b][3] + pad_px for a in over for b in over
                 if a[1] == b[0]] or [0.0])
    cell_w = (width - left - right - (ncols - 1) * gap_x) / ncols
    cell_h = (height - bottom - top - (nrows - 1) * gap_y) / nrows
    if cell_w <= 0 or cell_h <= 0:
        return {}
    return {"left": left / width, "right": 1.0 - right / width,
            "bottom": bottom / height, "top": 1.0 - top / height,
            "wspace": gap_x / cell_w, "hspace": gap_y / cell_h}
