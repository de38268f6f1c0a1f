"""The layout guarantee, checked on a drawn Figure: every text inside the figure, and no axes
frame covering another cell's tick labels, axis labels, title or legend.

Shared by the layout tests of modalid's and hexvib's figures.
"""

import io

TOLERANCE_PX = 1.0
"""Slack of the containment and overlap checks [px]: extents are rounded to whole pixels."""


def _cell(ax):
    spec = ax.get_subplotspec() if hasattr(ax, "get_subplotspec") else None
    if spec is None:
        return None
    top = spec.get_topmost_subplotspec()
    return (id(top.get_gridspec()), top.rowspan.start, top.rowspan.stop, top.colspan.start,
            top.colspan.stop)


def _overlap(a, b) -> bool:
    return (min(a.x1, b.x1) - max(a.x0, b.x0) > TOLERANCE_PX
            and min(a.y1, b.y1) - max(a.y0, b.y0) > TOLERANCE_PX)


def _decorations(ax, renderer):
    """Extents [px] of what an axes draws around its frame: its axes' tick labels and labels,
    its titles and its legend."""
    boxes = []
    if not hasattr(ax, "get_zlim"):
        boxes += [axis.get_tightbbox(renderer) for axis in (ax.xaxis, ax.yaxis)]
    boxes += [t.get_window_extent(renderer) for t in (ax.title, ax._left_title,
                                                       ax._right_title) if t.get_text()]
    if ax.get_legend() is not None:
        boxes.append(ax.get_legend().get_window_extent(renderer))
    return [b for b in boxes if b is not None and b.width > 0 and b.height > 0]


def _drawn_texts(fig):
    """Every visible, non-empty text the figure draws: tick labels only of the ticks inside
    the view limits (the others exist but are not drawn)."""
    from matplotlib.text import Text

    tick_labels, drawn = set(), []
    for ax in fig.axes:
        for axis in ax._axis_map.values():
            for tick in axis.get_major_ticks() + axis.get_minor_ticks():
                tick_labels.update({id(tick.label1), id(tick.label2)})
            if hasattr(ax, "get_zlim"):
                continue  # 3-D tick labels are placed while drawn: see the axes' extent
            for tick in axis._update_ticks():
                drawn += [label for label in (tick.label1, tick.label2)
                          if label.get_visible() and label.get_text().strip()]
    drawn += [t for t in fig.findobj(Text) if id(t) not in tick_labels
              and t.get_visible() and t.get_text().strip()]
    return drawn


def layout_problems(fig, *, dpi: float = 100.0) -> list[str]:
    """Draw ``fig`` as ``savefig`` does (its layout engine runs) and list what breaks the
    guarantee; empty when nothing does."""
    fig.savefig(io.BytesIO(), format="png", dpi=dpi)
    fig.set_dpi(dpi)
    fig.canvas.draw()
    renderer = fig._get_renderer()
    page = fig.bbox
    problems = []
    for text in _drawn_texts(fig):
        box = text.get_window_extent(renderer)
        if (box.x0 < page.x0 - TOLERANCE_PX or box.y0 < page.y0 - TOLERANCE_PX
                or box.x1 > page.x1 + TOLERANCE_PX or box.y1 > page.y1 + TOLERANCE_PX):
            problems.append(f"text {text.get_text()!r} at {box.bounds} leaves the figure "
                            f"{page.bounds}")
    for ax in fig.axes:
        box = ax.get_tightbbox(renderer) if hasattr(ax, "get_zlim") else None
        if box is not None and (box.x0 < page.x0 - TOLERANCE_PX
                                or box.y0 < page.y0 - TOLERANCE_PX
                                or box.x1 > page.x1 + TOLERANCE_PX
                                or box.y1 > page.y1 + TOLERANCE_PX):
            problems.append(f"3-D axes {ax.get_title()!r} at {box.bounds} leaves the figure")
    for a in fig.axes:
        if not a.get_visible():
            continue
        for b in fig.axes:
            if b is a or not b.get_visible() or _cell(a) == _cell(b):
                continue  # an axes with its twin or colorbar shares one cell
            frame = b.get_window_extent(renderer)
            for box in _decorations(a, renderer):
                if _overlap(frame, box):
                    problems.append(f"axes {b.get_title() or b.get_label()!r} covers "
                                    f"{box.bounds} of axes {a.get_title() or a.get_label()!r}")
    figure_level = [t for t in (fig._suptitle, fig._supxlabel, fig._supylabel)
                    if t is not None and t.get_text()] + list(fig.legends)
    for artist in figure_level:
        box = artist.get_window_extent(renderer)
        for ax in fig.axes:
            if _overlap(ax.get_window_extent(renderer), box):
                problems.append(f"figure-level {type(artist).__name__} at {box.bounds} "
                                f"covers axes {ax.get_title()!r}")
    return problems
