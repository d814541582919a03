"""PNG plots of a sweep's results (matplotlib, Agg canvas: no display, no global backend switch).

What is drawn depends on the axes that vary:

- one axis: the metric against it (mean over seeds, min–max band when repeated);
- two axes on a full grid: a heatmap (cells annotated, lowest cell outlined) and, when the
  second axis has few values, the metric against the first with one line per value of the second;
- two scattered axes (random / Latin hypercube): the samples coloured by the metric;
- more axes: the metric against each axis, every case a point.

Diverged cases have no meaningful error: they are marked (red ×, hatched cells), never
averaged in. Failed cases are marked in grey.

Cost: every figure has a fixed layout, computed from the measured size of its texts (the tick labels,
labels, titles and legend entries it will draw) before anything is drawn, so a figure is drawn once
(no constrained-layout passes); minor ticks are off, legends have a fixed place (beside the axes or
under them, never "best"), and the PNG is written with light compression. Importing matplotlib
(~0.5 s) is most of what a sweep's plots cost: :mod:`trackctl.sweep.plotter` does it in a separate
process while the cases run.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

METRIC_LABELS: dict[str, tuple[str, str]] = {
    "rms_error": ("RMS tracking error", "rad"),
    "max_abs_error": ("max |tracking error|", "rad"),
    "final_error": ("final |tracking error|", "rad"),
    "peak_voltage": ("peak voltage", "V"),
    "peak_current": ("peak current", "A"),
    "peak_torque": ("peak joint torque", "N·m"),
    "saturated_fraction": ("saturated fraction", "–"),
    "wall_time_s": ("wall time per case", "s"),
    "sim_time_s": ("simulated time", "s"),
}
MAX_HUE_LINES = 8
DIVERGED_COLOUR = "#d62728"
FAILED_COLOUR = "#7f7f7f"
DPI = 110
#: zlib level of the PNGs: 1 writes a plot in a third of the time of the default 6, files ~10 % larger.
PNG_COMPRESSION = 1

# font sizes [pt]
_TITLE, _SUBTITLE, _TICK, _LABEL, _LEGEND, _CELL = 12.0, 8.5, 10.0, 10.0, 8.0, 7.0
_PAD = 6.0  # figure edge to the outermost text [pt]
_TICK_SPACE = 3.5 + 3.5  # tick length + tick label pad [pt] (matplotlib's defaults)
_LABEL_PAD = 4.0  # axis label to tick labels [pt]
_STEPS = (1.0, 2.0, 2.5, 5.0, 10.0)  # linear ticks every 1, 2, 2.5 or 5 × 10ⁿ


def metric_label(metric: str) -> str:
    """``RMS tracking error [rad]``; per-joint columns ``rms_error_per_joint/J`` keep their name."""
    base = metric.split("/")[0].removesuffix("_per_joint")
    name, unit = METRIC_LABELS.get(base, (metric, ""))
    if "/" in metric:
        name = f"{name}, joint {metric.split('/', 1)[1]}"
    return f"{name} [{unit}]" if unit else name


def axis_label(key: str, units: Mapping[str, str]) -> str:
    """``controller.kp [V/rad]``."""
    unit = units.get(key, "")
    return f"{key} [{unit}]" if unit else key


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.3g}"
    return str(value)


def _tick(value: float, _pos: Any = None) -> str:
    """A tick label: a plain number (no offset, no ×10ⁿ) with at most 4 significant digits."""
    if value == 0:
        return "0"
    if 1e-3 <= abs(value) < 1e5:
        return f"{value:.4g}" if abs(value) < 1e4 else f"{value:.0f}"
    return f"{value:.3g}"


def _cell(value: float) -> str:
    """A cell annotation: 3 significant digits, no exponent between 1e-3 and 1e5."""
    if 1e3 <= abs(value) < 1e5:
        return f"{value:.0f}"
    return f"{value:.3g}"


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _distinct(rows: Sequence[Mapping[str, Any]], key: str) -> list[Any]:
    values = {row.get(key) for row in rows if row.get(key) is not None}
    if all(_is_number(v) for v in values):
        return sorted(values)
    return sorted(values, key=str)


def _wide(values: Sequence[Any], ratio: float) -> bool:
    """Positive numbers spanning at least ``ratio``: worth a log scale."""
    nums = [float(v) for v in values if _is_number(v) and math.isfinite(float(v))]
    return bool(nums) and min(nums) > 0 and max(nums) / min(nums) >= ratio


def _file(out_dir: Path, *parts: str) -> Path:
    name = "_".join(parts).replace("/", "_").replace(" ", "_")
    return out_dir / f"{name}.png"


class _Groups:
    """Rows grouped by the values of some axes: ok metric values, diverged and failed counts."""

    def __init__(self, rows: Sequence[Mapping[str, Any]], keys: Sequence[str], metric: str) -> None:
        self.ok: dict[tuple[Any, ...], list[float]] = {}
        self.diverged: dict[tuple[Any, ...], int] = {}
        self.failed: dict[tuple[Any, ...], int] = {}
        self.within: dict[tuple[Any, ...], bool] = {}  # every ok row of the key within the drive rating
        for row in rows:
            key = tuple(row.get(k) for k in keys)
            if any(v is None for v in key):
                continue
            self.ok.setdefault(key, [])
            status = row.get("status")
            value: Any = row.get(metric)
            if status == "ok" and _is_number(value) and math.isfinite(float(value)):
                self.ok[key].append(float(value))
                self.within[key] = self.within.get(key, True) and row.get("within_rating") is True
            elif status == "diverged":
                self.diverged[key] = self.diverged.get(key, 0) + 1
            elif status == "failed":
                self.failed[key] = self.failed.get(key, 0) + 1

    def mean(self, key: tuple[Any, ...]) -> float:
        values = self.ok.get(key, [])
        return sum(values) / len(values) if values else float("nan")

    def span(self, key: tuple[Any, ...]) -> tuple[float, float]:
        values = self.ok.get(key, [])
        return (min(values), max(values)) if values else (float("nan"), float("nan"))


def _context(rows: Sequence[Mapping[str, Any]], repeats: int) -> str:
    n = len(rows)
    div = sum(1 for r in rows if r.get("status") == "diverged")
    fail = sum(1 for r in rows if r.get("status") == "failed")
    parts = [f"{n} cases"]
    if repeats > 1:
        parts.append(f"mean over {repeats} seeds (band: min–max)")
    if div:
        parts.append(f"{div} diverged (×)")
    if fail:
        parts.append(f"{fail} failed")
    return " · ".join(parts)


def _repeats(rows: Sequence[Mapping[str, Any]]) -> int:
    return len({r.get("seed") for r in rows}) or 1


# ---------------------------------------------------------------- fixed layout


class _Sheet:
    """A figure of a fixed size whose layout is computed from the measured size of its texts.

    All lengths are in pixels; :meth:`width` measures a text with the canvas's own renderer (font
    metrics only: nothing is drawn), so the margins fit what will be drawn, once.
    """

    def __init__(self, width_in: float, height_in: float) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.fig = Figure(figsize=(width_in, height_in), dpi=DPI)
        self.canvas = FigureCanvasAgg(self.fig)
        self.renderer = self.canvas.get_renderer()
        self.w, self.h = width_in * DPI, height_in * DPI
        self._fonts: dict[float, Any] = {}

    @staticmethod
    def pt(points: float) -> float:
        """Points in pixels."""
        return points * DPI / 72.0

    def size(self, text: str, points: float) -> tuple[float, float]:
        """(width, height) of one line of ``text`` at ``points`` [px]."""
        from matplotlib.font_manager import FontProperties

        font = self._fonts.get(points)
        if font is None:
            font = self._fonts[points] = FontProperties(size=points)
        if not text:
            return 0.0, 0.0
        w, h, _descent = self.renderer.get_text_width_height_descent(text, font, ismath=False)
        return float(w), float(h)

    def width(self, texts: Sequence[str], points: float) -> float:
        """The widest of ``texts`` [px]."""
        return max((self.size(t, points)[0] for t in texts), default=0.0)

    def line(self, points: float) -> float:
        """The height of a line of text at ``points`` [px]."""
        return self.size("Ag", points)[1]

    def titles(self, title: str, subtitle: str) -> float:
        """Figure title and a smaller subtitle under it, each shrunk to fit the width; the height
        they take from the top [px]."""
        room = self.w - 2 * self.pt(_PAD)
        top = self.pt(_PAD)
        for text, points, colour in ((title, _TITLE, "black"), (subtitle, _SUBTITLE, "#555555")):
            if not text:
                continue
            size = points
            while size > 6.0 and self.size(text, size)[0] > room:
                size -= 0.5
            y = 1.0 - top / self.h
            if colour == "black":
                self.fig.suptitle(text, fontsize=size, x=0.5, y=y, va="top", ha="center")
            else:
                self.fig.text(0.5, y, text, fontsize=size, color=colour, va="top", ha="center")
            top += self.line(size) + self.pt(5.0)
        return top + self.pt(4.0)

    def axes(self, left: float, bottom: float, right: float, top: float) -> Any:
        """An axes with these margins [px] from the figure's edges."""
        return self.fig.add_axes(
            (left / self.w, bottom / self.h, 1.0 - (left + right) / self.w, 1.0 - (bottom + top) / self.h)
        )

    def rect(self, left: float, bottom: float, width: float, height: float) -> Any:
        """An axes at a rectangle [px] (a colourbar)."""
        return self.fig.add_axes((left / self.w, bottom / self.h, width / self.w, height / self.h))

    def bottom_legend(self, handles: Sequence[Any], labels: Sequence[str], left: float) -> None:
        """One row of legend entries along the bottom edge, from ``left`` [px]."""
        anchor = (left / self.w, self.pt(_PAD - 3.0) / self.h)
        self.fig.legend(handles, labels, fontsize=_CELL, loc="lower left", frameon=False, ncols=len(handles),
                        bbox_to_anchor=anchor, borderaxespad=0.0)  # fmt: skip

    def save(self, path: Path) -> Path:
        self.fig.savefig(path, pil_kwargs={"compress_level": PNG_COMPRESSION})
        return path


def _tick_labels(values: Sequence[float], lo: float, hi: float, log: bool) -> list[str]:
    """The labels the value axis between ``lo`` and ``hi`` will show (see :func:`_value_locator`)."""
    locator = _value_locator(values, log)
    return [_tick(v) for v in locator.tick_values(lo, hi) if lo <= v <= hi]


def _spread(values: Sequence[float], log: bool) -> bool:
    """At most 12 values, no two closer than 7 % of their span (on the axis's scale): room for a tick
    label at each."""
    if not 0 < len(values) <= 12:
        return False
    at = sorted(math.log(v) if log else v for v in values)
    span = at[-1] - at[0]
    return span == 0 or min(b - a for a, b in itertools.pairwise(at)) >= 0.07 * span


def _log_locator(lo: float, hi: float) -> Any:
    """Log ticks: at 1, 2, 5 × 10ⁿ over up to three decades, at every decade (or every few) beyond."""
    from matplotlib.ticker import LogLocator

    decades = math.log10(hi / lo) if lo > 0 and hi > lo else 0.0
    return LogLocator(subs=(1.0, 2.0, 5.0) if decades <= 3.0 else (1.0,), numticks=9)


def _linear_locator() -> Any:
    """About six linear ticks at 1, 2, 2.5 or 5 × 10ⁿ steps."""
    from matplotlib.ticker import MaxNLocator

    return MaxNLocator(nbins=6, steps=list(_STEPS))


def _value_locator(values: Sequence[float], log: bool) -> Any:
    """Ticks of a numeric axis: at the swept values when they are few and spread (a grid), else 1-2-5
    decades or ~6 steps (sampled values)."""
    from matplotlib.ticker import FixedLocator

    if _spread(values, log):
        return FixedLocator(list(values))
    if log:
        return _log_locator(min(values), max(values))
    return _linear_locator()


def _limits(values: Sequence[float], log: bool) -> tuple[float, float]:
    lo, hi = min(values), max(values)
    if log:
        return lo / 1.25, hi * 1.25
    pad = 0.05 * (hi - lo) if hi > lo else 0.1 * abs(lo) or 0.5
    return lo - pad, hi + pad


@dataclass(frozen=True)
class _Scale:
    """A numeric or categorical axis of swept values: where each value sits, ticks and labels."""

    values: list[Any]
    numeric: bool
    positions: dict[Any, float]
    log: bool
    limits: tuple[float, float]
    labels: list[str]  # the tick labels that will be shown

    @staticmethod
    def of(values: Sequence[Any]) -> _Scale:
        if values and all(_is_number(v) for v in values):
            nums = [float(v) for v in values]
            log = _wide(nums, 20)
            limits = _limits(nums, log)
            return _Scale(list(values), True, {v: float(v) for v in values}, log, limits,
                          _tick_labels(nums, *limits, log))  # fmt: skip
        labels = [_fmt(v) for v in values]
        positions = {v: float(i) for i, v in enumerate(values)}
        return _Scale(list(values), False, positions, False, (-0.5, len(values) - 0.5), labels)

    def apply(self, ax: Any, which: str) -> None:
        """Scale, limits, ticks and plain labels on ``ax``'s ``which`` axis (x or y)."""
        from matplotlib.ticker import FixedLocator, FuncFormatter, NullLocator

        axis = ax.xaxis if which == "x" else ax.yaxis
        if not self.numeric:
            labels = self.labels
            axis.set_major_locator(FixedLocator(list(self.positions.values())))
            axis.set_major_formatter(
                FuncFormatter(lambda x, _pos: labels[round(x)] if 0 <= round(x) < len(labels) else "")
            )
        else:
            if self.log:
                (ax.set_xscale if which == "x" else ax.set_yscale)("log")
            axis.set_major_locator(_value_locator([float(v) for v in self.values], self.log))
            axis.set_major_formatter(FuncFormatter(_tick))
        axis.set_minor_locator(NullLocator())
        (ax.set_xlim if which == "x" else ax.set_ylim)(*self.limits)  # diverged/failed-only values too


def _metric_scale(values: Sequence[float], log_ratio: float = 50.0) -> _Scale:
    """The metric's axis: linear, or log over a wide positive range; ~6 ticks."""
    finite = [v for v in values if math.isfinite(v)]
    if not finite:
        return _Scale([], True, {}, False, (0.0, 1.0), _tick_labels([], 0.0, 1.0, False))
    log = _wide(finite, log_ratio)
    lo, hi = min(finite), max(finite)
    if log:
        limits = (lo / 1.15, hi * 1.15)
    else:
        pad = 0.05 * (hi - lo) if hi > lo else 0.1 * abs(lo) or 0.5
        limits = (lo - pad, hi + pad)

    locator = _log_locator(*limits) if log else _linear_locator()
    labels = [_tick(v) for v in locator.tick_values(*limits) if limits[0] <= v <= limits[1]]
    return _Scale([], True, {}, log, limits, labels)


def _apply_metric_scale(ax: Any, scale: _Scale, which: str = "y") -> None:
    from matplotlib.ticker import FuncFormatter, NullLocator

    axis = ax.xaxis if which == "x" else ax.yaxis
    if scale.log:
        (ax.set_xscale if which == "x" else ax.set_yscale)("log")
        axis.set_major_locator(_log_locator(*scale.limits))
    else:
        axis.set_major_locator(_linear_locator())
    axis.set_major_formatter(FuncFormatter(_tick))
    axis.set_minor_locator(NullLocator())
    (ax.set_xlim if which == "x" else ax.set_ylim)(*scale.limits)


def _left_margin(sheet: _Sheet, tick_labels: Sequence[str]) -> float:
    """Room for the y tick labels and the y label [px]."""
    return (
        sheet.pt(_PAD) + sheet.line(_LABEL) + sheet.pt(_LABEL_PAD) + sheet.width(tick_labels, _TICK)
        + sheet.pt(_TICK_SPACE)
    )  # fmt: skip


def _bottom_margin(sheet: _Sheet, tick_labels: Sequence[str], rotation: float = 0.0) -> float:
    """Room for the x tick labels (``rotation`` degrees) and the x label [px]."""
    line = sheet.line(_TICK)
    if rotation:
        a = math.radians(rotation)
        ticks = sheet.width(tick_labels, _TICK) * math.sin(a) + line * math.cos(a)
    else:
        ticks = line
    return sheet.pt(_PAD) + sheet.line(_LABEL) + sheet.pt(_LABEL_PAD) + ticks + sheet.pt(_TICK_SPACE)


def _legend_width(sheet: _Sheet, labels: Sequence[str], title: str | None) -> float:
    """Width of a legend (fontsize ``_LEGEND``, handles 2 em long) with these entries [px]."""
    em = sheet.pt(_LEGEND)
    entries = sheet.width(labels, _LEGEND) + 2.8 * em  # handle 2.0 em + text pad 0.8 em
    head = sheet.width([title], _LEGEND) if title else 0.0
    return max(entries, head) + 2.0 * em  # border pad and frame


def _markers(ax: Any, xs_div: list[float], xs_fail: list[float]) -> list[Any]:
    """Diverged (red ×) and failed (grey X) values on top of the axes; their legend handles."""
    on_top = {"transform": ax.get_xaxis_transform(), "zorder": 5, "clip_on": False}  # y in axes fraction
    handles = []
    if xs_div:
        handles.append(ax.scatter(xs_div, [0.96] * len(xs_div), marker="x", s=50, color=DIVERGED_COLOUR,
                                  **on_top))  # fmt: skip
    if xs_fail:
        handles.append(ax.scatter(xs_fail, [0.92] * len(xs_fail), marker="X", s=40, color=FAILED_COLOUR,
                                  **on_top))  # fmt: skip
    return handles


def _side_legend(sheet: _Sheet, ax: Any, handles: Sequence[Any], labels: Sequence[str], title: str | None,
                 x: float, top: float) -> None:  # fmt: skip
    """A legend beside the axes, its top-left corner at (``x``, ``top`` from the figure's top) [px]."""
    ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(x / sheet.w, 1.0 - top / sheet.h),
              bbox_transform=sheet.fig.transFigure, borderaxespad=0.0, fontsize=_LEGEND, title=title,
              title_fontsize=_LEGEND)  # fmt: skip


# ---------------------------------------------------------------- the plots


def line_plot(
    rows: Sequence[Mapping[str, Any]],
    x: str,
    hue: str | None,
    metric: str,
    path: Path,
    *,
    title: str,
    units: Mapping[str, str],
) -> Path:
    """The metric against ``x``, one line per value of ``hue``."""
    xs = _distinct(rows, x)
    xscale = _Scale.of(xs)
    hues: list[Any] = _distinct(rows, hue) if hue else [None]
    groups = _Groups(rows, [x, hue] if hue else [x], metric)
    series = []
    div_x: set[float] = set()
    fail_x: set[float] = set()
    for h in hues:
        keys = [(v, h) if hue else (v,) for v in xs]
        series.append((h, keys, [groups.mean(k) for k in keys]))
        div_x.update(xscale.positions[k[0]] for k in keys if groups.diverged.get(k))
        fail_x.update(xscale.positions[k[0]] for k in keys if groups.failed.get(k))
    y_all = [v for _h, _k, py in series for v in py if math.isfinite(v)]
    spans = [groups.span(k) for _h, keys, _py in series for k in keys if len(groups.ok.get(k, [])) > 1]
    yscale = _metric_scale(y_all + [v for s in spans for v in s])

    sheet = _Sheet(7.0, 4.6)
    name = metric_label(metric).split(" [")[0]
    by = f", one line per {hue}" if hue else ""
    top = sheet.titles(f"{title}: {name} vs {x}{by}", _context(rows, _repeats(rows)))
    legend_labels = [_fmt(h) for h in hues] if hue else []
    marks = (["diverged (any seed)"] if div_x else []) + (["failed"] if fail_x else [])
    legend_title = axis_label(hue, units) if hue else None
    overhang = sheet.width(xscale.labels[-1:], _TICK) / 2
    gap = max(sheet.pt(10.0), overhang + sheet.pt(4.0))
    right = sheet.pt(_PAD) + overhang
    if legend_labels or marks:
        right = gap + _legend_width(sheet, legend_labels + marks, legend_title) + sheet.pt(_PAD)
    left = _left_margin(sheet, yscale.labels)
    ax = sheet.axes(left, _bottom_margin(sheet, xscale.labels), right, top)

    cmap = _colormap("viridis" if hue else "tab10")
    handles = []
    for i, (_h, keys, py) in enumerate(series):
        px = [xscale.positions[v] for v in xs]
        colour = cmap(i / max(len(hues) - 1, 1)) if hue else cmap(0)
        (line,) = ax.plot(px, py, marker="o", ms=4, color=colour)
        handles.append(line)
        if any(len(groups.ok.get(k, [])) > 1 for k in keys):
            lo_hi = [groups.span(k) for k in keys]
            ax.fill_between(px, [a for a, _ in lo_hi], [b for _, b in lo_hi], color=colour, alpha=0.18, lw=0)
    extra = _markers(ax, sorted(div_x), sorted(fail_x))
    xscale.apply(ax, "x")
    _apply_metric_scale(ax, yscale)
    ax.set_xlabel(axis_label(x, units), fontsize=_LABEL)
    ax.set_ylabel(metric_label(metric), fontsize=_LABEL)
    ax.grid(True, which="major", alpha=0.3)
    if legend_labels or marks:
        _side_legend(sheet, ax, (handles if hue else []) + extra, legend_labels + marks, legend_title,
                     sheet.w - right + gap, top)  # fmt: skip
    return sheet.save(path)


def _colormap(name: str) -> Any:
    from matplotlib import colormaps

    return colormaps[name]


def _norm(values: Sequence[float]) -> Any:
    from matplotlib.colors import LogNorm, Normalize

    finite = [v for v in values if math.isfinite(v)]
    if not finite:
        return Normalize(0.0, 1.0)
    if _wide(finite, 50):
        return LogNorm(min(finite), max(finite))
    lo, hi = min(finite), max(finite)
    return Normalize(lo, hi if hi > lo else lo + 1e-12)


def _colourbar(sheet: _Sheet, mappable: Any, norm: Any, label: str, x: float, bottom: float,
               height: float) -> Any:  # fmt: skip
    """A colourbar at ``x`` [px] from the left, ``bottom`` and ``height`` [px], plain tick labels."""
    from matplotlib.colors import LogNorm
    from matplotlib.ticker import FuncFormatter, NullLocator

    cax = sheet.rect(x, bottom, sheet.pt(11.0), height)
    bar = sheet.fig.colorbar(mappable, cax=cax)
    log = isinstance(norm, LogNorm)
    bar.locator = _log_locator(float(norm.vmin), float(norm.vmax)) if log else _linear_locator()
    bar.formatter = FuncFormatter(_tick)
    cax.yaxis.set_minor_locator(NullLocator())
    bar.set_label(label, fontsize=_LABEL)
    return bar


def _colourbar_room(sheet: _Sheet, norm: Any) -> float:
    """Width of a colourbar with its tick labels and label, plus the gap before it [px]."""
    from matplotlib.colors import LogNorm

    lo, hi = float(norm.vmin), float(norm.vmax)
    locator = _log_locator(lo, hi) if isinstance(norm, LogNorm) else _linear_locator()
    labels = [_tick(v) for v in locator.tick_values(lo, hi) if lo <= v <= hi]
    return (
        sheet.pt(12.0) + sheet.pt(11.0) + sheet.pt(_TICK_SPACE) + sheet.width(labels, _TICK)
        + sheet.pt(_LABEL_PAD) + sheet.line(_LABEL) + sheet.pt(_PAD)
    )  # fmt: skip


def heatmap(
    rows: Sequence[Mapping[str, Any]],
    x: str,
    y: str,
    metric: str,
    path: Path,
    *,
    title: str,
    units: Mapping[str, str],
) -> Path:
    """The metric over a full two-axis grid: one cell per (x, y), diverged cells hatched."""
    import numpy as np
    from matplotlib.patches import Patch, Rectangle

    xs, ys = _distinct(rows, x), _distinct(rows, y)
    groups = _Groups(rows, [x, y], metric)
    grid = np.full((len(ys), len(xs)), np.nan)
    for j, vy in enumerate(ys):
        for i, vx in enumerate(xs):
            grid[j, i] = groups.mean((vx, vy))
    norm = _norm(list(grid.ravel()))
    handles = []
    if groups.diverged:
        handles.append(Patch(facecolor="#eeeeee", edgecolor=DIVERGED_COLOUR, hatch="xx", label="diverged"))
    if any(groups.diverged.get(k) and groups.ok.get(k) for k in groups.ok):
        handles.append(Patch(facecolor="none", edgecolor="none", label="* some seeds diverged"))
    if groups.failed:
        handles.append(Patch(facecolor="#eeeeee", edgecolor=FAILED_COLOUR, hatch="xx", label="failed"))
    lowest = None
    rated = np.array([[groups.within.get((vx, vy), False) for vx in xs] for vy in ys], dtype=bool)
    candidates = np.where(rated, grid, np.nan) if rated.any() else grid  # within the rating, when known
    if np.isfinite(candidates).any():
        lowest = tuple(int(k) for k in np.unravel_index(np.nanargmin(candidates), grid.shape))
        label = "lowest within the drive rating" if rated.any() else "lowest"
        handles.append(Patch(facecolor="none", edgecolor="#ff7f0e", lw=2.5, label=label))

    sheet = _Sheet(7.2, 5.2)
    name = metric_label(metric).split(" [")[0]
    top = sheet.titles(f"{title}: {name} over {x} × {y}", _context(rows, _repeats(rows)))
    xlabels, ylabels = (
        [_tick(v) if _is_number(v) else _fmt(v) for v in xs],
        [_tick(v) if _is_number(v) else _fmt(v) for v in ys],
    )
    rotation = 30.0 if len(xs) > 6 else 0.0
    legend_row = sheet.line(_LEGEND) + sheet.pt(8.0) if handles else 0.0
    bottom = _bottom_margin(sheet, xlabels, rotation) + legend_row
    left = _left_margin(sheet, ylabels)
    right = _colourbar_room(sheet, norm)
    ax = sheet.axes(left, bottom, right, top)
    cmap = _colormap("viridis")
    mesh = ax.pcolormesh(np.arange(len(xs) + 1) - 0.5, np.arange(len(ys) + 1) - 0.5,
                         np.ma.masked_invalid(grid), cmap=cmap, norm=norm, shading="flat")  # fmt: skip
    label = metric_label(metric) + (" (mean over seeds)" if _repeats(rows) > 1 else "")
    _colourbar(sheet, mesh, norm, label, sheet.w - right + sheet.pt(12.0), bottom, sheet.h - top - bottom)
    annotate = len(xs) * len(ys) <= 144
    box = {"facecolor": "white", "edgecolor": "none", "alpha": 0.85, "pad": 1.5}
    for j, vy in enumerate(ys):
        for i, vx in enumerate(xs):
            key = (vx, vy)
            value = grid[j, i]
            if not math.isfinite(value):
                bad = DIVERGED_COLOUR if groups.diverged.get(key) else FAILED_COLOUR
                ax.add_patch(Rectangle((i - 0.5, j - 0.5), 1, 1, facecolor="#eeeeee", edgecolor=bad,
                                       hatch="xx", lw=0))  # fmt: skip
                text = "diverged" if groups.diverged.get(key) else "failed" if groups.failed.get(key) else ""
                if annotate and text:
                    ink = "#5a0000" if text == "diverged" else "#333333"
                    ax.text(i, j, text, ha="center", va="center", fontsize=_CELL, color=ink, bbox=box)
            elif annotate:
                rgba = cmap(norm(value))
                light = 0.299 * rgba[0] + 0.587 * rgba[1] + 0.114 * rgba[2] > 0.55
                mark = "*" if groups.diverged.get(key) else ""
                ax.text(i, j, f"{_cell(value)}{mark}", ha="center", va="center", fontsize=_CELL,
                        color="black" if light else "white")  # fmt: skip
    if lowest is not None:
        row_i, col_i = lowest
        ax.add_patch(
            Rectangle((col_i - 0.5, row_i - 0.5), 1, 1, facecolor="none", edgecolor="#ff7f0e", lw=2.5)
        )
    from matplotlib.ticker import FixedLocator, NullLocator

    ax.xaxis.set_major_locator(FixedLocator(list(range(len(xs)))))
    ax.set_xticklabels(xlabels, rotation=rotation, ha="right" if rotation else "center")
    ax.yaxis.set_major_locator(FixedLocator(list(range(len(ys)))))
    ax.set_yticklabels(ylabels)
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_minor_locator(NullLocator())
    ax.set_xlim(-0.5, len(xs) - 0.5)
    ax.set_ylim(-0.5, len(ys) - 0.5)
    ax.set_xlabel(axis_label(x, units), fontsize=_LABEL)
    ax.set_ylabel(axis_label(y, units), fontsize=_LABEL)
    if handles:
        sheet.bottom_legend(handles, [str(h.get_label()) for h in handles], left)
    return sheet.save(path)


def scatter_plot(
    rows: Sequence[Mapping[str, Any]],
    x: str,
    y: str | None,
    metric: str,
    path: Path,
    *,
    title: str,
    units: Mapping[str, str],
) -> Path:
    """Every case a point: (x, metric), or (x, y) coloured by the metric."""
    ok = [r for r in rows if r.get("status") == "ok" and _is_number(r.get(metric)) and r.get(x) is not None]
    bad = [r for r in rows if r.get("status") in ("diverged", "failed") and r.get(x) is not None]
    xscale = _Scale.of(_distinct(rows, x))
    pos = xscale.positions
    sheet = _Sheet(7.0, 4.6)
    name = metric_label(metric).split(" [")[0]
    overhang = sheet.width(xscale.labels[-1:], _TICK) / 2
    bottom = _bottom_margin(sheet, xscale.labels)
    if y is None:
        top = sheet.titles(f"{title}: {name} vs {x} (every case)", _context(rows, 1))
        values = [float(r[metric]) for r in ok]
        yscale = _metric_scale(values)
        div_x = [pos[r[x]] for r in bad if r["status"] == "diverged"]
        fail_x = [pos[r[x]] for r in bad if r["status"] == "failed"]
        marks = (["diverged (any seed)"] if div_x else []) + (["failed"] if fail_x else [])
        gap = max(sheet.pt(10.0), overhang + sheet.pt(4.0))
        right = sheet.pt(_PAD) + overhang
        if marks:
            right = gap + _legend_width(sheet, marks, None) + sheet.pt(_PAD)
        ax = sheet.axes(_left_margin(sheet, yscale.labels), bottom, right, top)
        ax.scatter([pos[r[x]] for r in ok], values, s=18, alpha=0.8)
        extra = _markers(ax, div_x, fail_x)
        _apply_metric_scale(ax, yscale)
        ax.set_ylabel(metric_label(metric), fontsize=_LABEL)
        if marks:
            _side_legend(sheet, ax, extra, marks, None, sheet.w - right + gap, top)
    else:
        top = sheet.titles(f"{title}: {name} over {x} × {y}", _context(rows, 1))
        yscale = _Scale.of(_distinct(rows, y))
        both = [r for r in ok if r.get(y) is not None]
        values = [float(r[metric]) for r in both]
        norm = _norm(values)
        right = _colourbar_room(sheet, norm)
        div = [r for r in bad if r.get(y) is not None]
        legend_row = sheet.line(_LEGEND) + sheet.pt(8.0) if div else 0.0
        left = _left_margin(sheet, yscale.labels)
        ax = sheet.axes(left, bottom + legend_row, right, top)
        points = ax.scatter([pos[r[x]] for r in both], [yscale.positions[r[y]] for r in both], c=values,
                            cmap="viridis", norm=norm, s=30, edgecolors="none")  # fmt: skip
        _colourbar(sheet, points, norm, metric_label(metric), sheet.w - right + sheet.pt(12.0),
                   bottom + legend_row, sheet.h - top - bottom - legend_row)  # fmt: skip
        if div:
            marker = ax.scatter([pos[r[x]] for r in div], [yscale.positions[r[y]] for r in div], marker="x",
                                s=40, color=DIVERGED_COLOUR)  # fmt: skip
            sheet.bottom_legend([marker], ["diverged / failed"], left)
        ax.set_ylabel(axis_label(y, units), fontsize=_LABEL)
        yscale.apply(ax, "y")
    xscale.apply(ax, "x")
    ax.set_xlabel(axis_label(x, units), fontsize=_LABEL)
    ax.grid(True, which="major", alpha=0.3)
    return sheet.save(path)


def _full_grid(rows: Sequence[Mapping[str, Any]], a: str, b: str) -> bool:
    present = {(r.get(a), r.get(b)) for r in rows if r.get(a) is not None and r.get(b) is not None}
    return len(present) == len(_distinct(rows, a)) * len(_distinct(rows, b))


def varied_axes(rows: Sequence[Mapping[str, Any]], axes: Sequence[str]) -> list[str]:
    """The axes with more than one value among ``rows`` (none: nothing to plot)."""
    return [a for a in axes if len(_distinct(rows, a)) > 1]


@dataclass(frozen=True)
class PlotJob:
    """One plot of a sweep: which kind, of which metric over which axes, to which file (picklable: a
    plotting process gets the rows once and then one job at a time)."""

    kind: str  # line | heatmap | scatter
    metric: str
    x: str
    other: str | None  # the hue (line), the y axis (heatmap, scatter), or None
    path: Path

    def draw(self, rows: Sequence[Mapping[str, Any]], *, title: str, units: Mapping[str, str]) -> Path:
        """Draw this plot from ``rows``; its PNG's path."""
        if self.kind == "heatmap":
            assert self.other is not None
            return heatmap(rows, self.x, self.other, self.metric, self.path, title=title, units=units)
        if self.kind == "scatter":
            return scatter_plot(rows, self.x, self.other, self.metric, self.path, title=title, units=units)
        return line_plot(rows, self.x, self.other, self.metric, self.path, title=title, units=units)


def plan_plots(
    rows: Sequence[Mapping[str, Any]],
    axes: Sequence[str],
    out_dir: Path,
    *,
    metrics: Sequence[str] = ("rms_error",),
    x: str | None = None,
    hue: str | None = None,
) -> list[PlotJob]:
    """The plots that fit the varied axes (none if nothing varies), in the order they are listed.

    With ``x`` and ``hue`` given, an axis that follows them (a case set both a plant's payload and the
    model's, say) does not count: when each (x, hue) pair is one row, the plots are those of x and hue.
    """
    varied = varied_axes(rows, axes)
    if x in varied and hue in varied and x != hue and len(varied) > 2:
        pairs = [(r.get(x), r.get(hue)) for r in rows]
        if len(set(pairs)) == len(pairs):
            varied = [x, hue]
    if x is not None and x in varied:
        varied.remove(x)
        varied.insert(0, x)
    if hue is not None and hue in varied and hue != x:
        varied.remove(hue)
        varied.insert(1, hue)
    jobs: list[PlotJob] = []
    if not varied or not rows:
        return jobs
    for metric in metrics:
        if len(varied) == 1:
            a = varied[0]
            jobs.append(PlotJob("line", metric, a, None, _file(out_dir, metric, "vs", a)))
        elif len(varied) == 2:
            a, b = varied
            if x is None and len(_distinct(rows, b)) > len(_distinct(rows, a)):
                a, b = b, a
            if _full_grid(rows, a, b):
                jobs.append(PlotJob("heatmap", metric, a, b, _file(out_dir, metric, "heatmap", a, b)))
                if len(_distinct(rows, b)) <= MAX_HUE_LINES:
                    jobs.append(PlotJob("line", metric, a, b, _file(out_dir, metric, "vs", a, "by", b)))
            else:
                jobs.append(PlotJob("scatter", metric, a, b, _file(out_dir, metric, "scatter", a, b)))
        else:
            jobs.extend(PlotJob("scatter", metric, a, None, _file(out_dir, metric, "vs", a)) for a in varied)
    return jobs


def plot_sweep(
    rows: Sequence[Mapping[str, Any]],
    axes: Sequence[str],
    out_dir: Path,
    *,
    title: str,
    metrics: Sequence[str] = ("rms_error",),
    x: str | None = None,
    hue: str | None = None,
    units: Mapping[str, str] | None = None,
) -> list[Path]:
    """Write the plots that fit the varied axes, in this process; return their paths (none if nothing
    varies)."""
    jobs = plan_plots(rows, axes, out_dir, metrics=metrics, x=x, hue=hue)
    return [job.draw(rows, title=title, units=units or {}) for job in jobs]
