"""Views of neighbouring MjData arrays as one contiguous block, for one-copy-per-tick logging.

MuJoCo keeps every per-step array of an ``MjData`` (``qpos``, ``qvel``, ``ctrl``, ``xpos`` ...)
in one buffer, in a fixed order with small alignment gaps. :class:`ArenaRows` takes the arrays
a loop must log, sorts them by address and groups neighbours into spans; each span is a
float64 view of the data's own memory from its first array to its last, so that logging a
tick is one slice assignment per span (``rows[i] = span``) however many arrays it holds.
After the loop :meth:`ArenaRows.field` cuts each array's columns back out of the rows.
Bytes between the arrays are copied along and never read.

:func:`arena_view` is the same view for a kernel: ``qpos`` … ``qvel`` as one vector, so a
linear feedback of the whole state is one matrix product (the gap is zeroed once and is
not used by MuJoCo).

The views point into the data: they are valid while that ``MjData`` lives (the owner keeps
a reference to it).
"""

from __future__ import annotations

import ctypes
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

MAX_GAP = 1024  # [bytes] neighbours closer than this share a span (at most this much copied in vain)


def _address(array: np.ndarray) -> int:
    return int(array.ctypes.data)


def raw_view(data: mujoco.MjData, start: int, count: int) -> np.ndarray:
    """``count`` float64 values of ``data``'s memory from address ``start`` (a view, not a copy)."""
    del data  # the caller keeps the data alive; the argument documents whose memory this is
    return np.ctypeslib.as_array((ctypes.c_double * count).from_address(start))


def arena_view(data: mujoco.MjData, first: str, last: str) -> tuple[np.ndarray, int] | None:
    """One float64 vector over ``data.<first>`` … ``data.<last>`` and the offset of ``last`` in it.

    None if the two arrays are not in that order, not 8-byte aligned or not within
    :data:`MAX_GAP` of each other. The gap between them is set to zero.
    """
    a, b = getattr(data, first), getattr(data, last)
    start, stop = _address(a), _address(b) + b.nbytes
    gap = _address(b) - (start + a.nbytes)
    if gap < 0 or gap > MAX_GAP or start % 8 or _address(b) % 8 or a.dtype != np.float64 != b.dtype:
        return None
    view = raw_view(data, start, (stop - start) // 8)
    view[a.size : (_address(b) - start) // 8] = 0.0
    return view, (_address(b) - start) // 8


@dataclass(frozen=True)
class _Place:
    span: int
    offset: int  # [float64 entries] into the span's row
    shape: tuple[int, ...]


class ArenaRows:
    """Preallocated rows of a set of MjData arrays, logged with one slice assignment per span."""

    def __init__(self, data: mujoco.MjData, names: Sequence[str], rows: int, max_gap: int = MAX_GAP) -> None:
        self.data = data  # the views below point into its memory
        arrays = {name: getattr(data, name) for name in names}
        ordered = sorted((a for a in arrays.items() if a[1].size), key=lambda item: _address(item[1]))
        groups: list[list[tuple[str, np.ndarray]]] = []
        for name, array in ordered:
            if array.dtype != np.float64 or not array.flags.c_contiguous or _address(array) % 8:
                raise ValueError(f"MjData.{name} is not a contiguous float64 array")
            if groups:
                last = groups[-1][-1][1]
                if 0 <= _address(array) - (_address(last) + last.nbytes) <= max_gap:
                    groups[-1].append((name, array))
                    continue
            groups.append([(name, array)])
        self.spans: list[np.ndarray] = []
        self.buffers: list[np.ndarray] = []
        self._places: dict[str, _Place] = {}
        for index, group in enumerate(groups):
            start = _address(group[0][1])
            stop = _address(group[-1][1]) + group[-1][1].nbytes
            self.spans.append(raw_view(data, start, (stop - start) // 8))
            self.buffers.append(np.zeros((rows, (stop - start) // 8)))
            for name, array in group:
                self._places[name] = _Place(index, (_address(array) - start) // 8, array.shape)
        for name, array in arrays.items():
            if not array.size:
                self._places[name] = _Place(-1, 0, array.shape)

    @property
    def pairs(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """(row buffer, span view) per span: logging tick i is ``buffer[i] = span`` for each."""
        return list(zip(self.buffers, self.spans, strict=True))

    def bytes_per_row(self) -> int:
        """Bytes copied per logged tick."""
        return sum(span.nbytes for span in self.spans)

    def field(self, name: str, rows: int, lag: int = 0, *, copy: bool = True) -> np.ndarray:
        """Rows ``lag`` … ``lag + rows`` of array ``name``: a contiguous (rows, *shape) copy, or with
        ``copy=False`` a (rows, size) view into the row buffer (valid until the next logging)."""
        place = self._places[name]
        size = int(np.prod(place.shape))
        if place.span < 0:
            return np.zeros((rows, *place.shape) if copy else (rows, size))
        block = self.buffers[place.span][lag : lag + rows, place.offset : place.offset + size]
        # a copy even where the slice is contiguous already (one row): the buffer is written again
        return block.copy().reshape(rows, *place.shape) if copy else block

    def store(self, name: str, row: int) -> None:
        """Copy the live array ``name`` into row ``row`` (e.g. a last row after the loop)."""
        place = self._places[name]
        if place.span >= 0:
            size = int(np.prod(place.shape))
            self.buffers[place.span][row, place.offset : place.offset + size] = np.ravel(
                getattr(self.data, name)
            )
