"""Affine laws bound to a run: a command that is affine in arrays the loop keeps current.

Many laws of the chapter are affine in the measured state z (and in model terms MuJoCo has just
computed): u_i = F[i] − W z, with F the reference terms of every tick of a block and W the feedback
gains. Made once per block of ticks (:meth:`trackctl.controller.Controller.start`), such a law costs
one or two calls a tick:

* :func:`affine_law`: u_i = F[i] − W z (one product and one subtraction);
* :class:`TickRows`: the matrices [B | f[i]] of a block of ticks, so that B y + f[i] is one product
  with y1 = [y; 1].
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import numpy as np

from trackctl.controller import Law, Run


def affine_law(w: np.ndarray, f: np.ndarray, run: Run) -> Law:
    """The law u_i = F[i] − W z: ``w`` (n, len z), ``f`` (ticks, n)."""
    rows_f = list(f)  # row views, made once
    z, out, tmp = run.z, run.command, np.zeros(f.shape[1])
    w_dot, subtract = w.dot, np.subtract  # bound once: ndarray.dot skips np.dot's dispatch

    def law(i: int) -> None:
        w_dot(z, tmp)
        subtract(rows_f[i], tmp, out)

    return law


class TickRows:
    """The matrices [B | f[i]] of the ticks i of a block, so that B y + f[i] is one product.

    A law whose command is u_i = B y + f[i] (f: a per-tick vector, e.g. the reference terms) keeps
    y1 = [y; 1] and computes u_i = ``rows[j]`` @ y1 (``dots[j](y1, out)``) for the block's row
    i = k·BLOCK + j (these blocks of :attr:`BLOCK` rows are within the loop's block of ticks).
    The matrices live in one block of :attr:`BLOCK` ticks: B is written once, f's rows for block k
    go into the last column when the law enters it (``if k != rows.block: rows.fill(k)``); memory
    stays constant whatever the run's length. Other per-tick arrays the law reads a row of (``vectors``,
    e.g. X_d) are kept the same way, a block at a time: row j of ``vector_rows[v]``.
    """

    BLOCK: ClassVar[int] = 256

    def __init__(
        self,
        b: np.ndarray,
        f: np.ndarray,
        blocks: Sequence[tuple[tuple[slice, slice], np.ndarray]] = (),
        vectors: Sequence[np.ndarray] = (),
    ) -> None:
        """``b`` (m, p) the constant part, ``f`` (ticks, m) the per-tick column; ``blocks``: other per-tick
        entries, each ((rows, columns) of B, their values for every tick (ticks, h, w)), in place of
        B's there; ``vectors``: other per-tick arrays (ticks, w) the law reads a row of, kept block by
        block too (:attr:`vector_rows`)."""
        self._f = f
        self._extra = tuple(blocks)
        self._blocks = np.empty((self.BLOCK, b.shape[0], b.shape[1] + 1))
        self._blocks[:, :, :-1] = b
        self.rows = list(self._blocks)  # the block's matrices (views), made once
        # their bound products: ``dots[j](y1, out)`` is ``rows[j] @ y1`` without np.dot's dispatch
        self.dots = [row.dot for row in self.rows]
        self._vectors = tuple(vectors)
        self._vector_blocks = [np.empty((self.BLOCK, a.shape[1])) for a in self._vectors]
        #: per array of ``vectors``, the rows of the current block (views, made once): row j of
        #: ``vector_rows[v]`` is ``vectors[v][k·BLOCK + j]`` once block k is filled
        self.vector_rows = [list(rows) for rows in self._vector_blocks]
        self.block = -1  # the block whose f rows are in place

    def set_constant(self, b: np.ndarray) -> None:
        """Replace B (same shape), e.g. when a payload changes the plant during the run."""
        self._blocks[:, :, :-1] = b
        if self._extra and self.block >= 0:
            self.fill(self.block)

    def fill(self, k: int) -> None:
        """Put the per-tick entries of block ``k`` in place: f's rows, the other blocks' and the vectors'."""
        lo = k * self.BLOCK
        hi = min(lo + self.BLOCK, self._f.shape[0])
        self._blocks[: hi - lo, :, -1] = self._f[lo:hi]
        for (rows, columns), values in self._extra:
            self._blocks[: hi - lo, rows, columns] = values[lo:hi]
        for into, values in zip(self._vector_blocks, self._vectors, strict=True):
            into[: hi - lo] = values[lo:hi]
        self.block = k
