"""Sequential column sums of pieces of a block (sums.c), built on first use like the loop; numpy where it cannot be.

`piece_sums(x, edges)` gives, for each piece rows edges[p] .. edges[p + 1] - 1 of the (rows, cols) array `x` (any
strides: the lean metrics pass the transpose of a block whose quantities are its contiguous rows), the column sums
added one after the other down the rows: what numpy's add.accumulate gives as its last row, bit for bit, at several
times its speed (numpy's accumulate neither adds independent columns at once nor runs fast on short rows).
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np

from ..errors import EngineError
from .build import library
from .compiled import FLAGS

SOURCE = Path(__file__).with_name("sums.c")
_LIB: list = []  # [the function, or None where it cannot be built]


def _function():
    if not _LIB:
        try:
            lib = ctypes.CDLL(str(library("quadcosim-sums", [SOURCE], flags=FLAGS, what="the lean metrics' sums")))
            fn = lib.qe_piece_sums
            fn.restype = None
            i64 = ctypes.c_int64
            fn.argtypes = [ctypes.c_void_p, i64, i64, i64, ctypes.c_void_p, i64, ctypes.c_void_p]
            _LIB.append(fn)
        except (EngineError, OSError):
            _LIB.append(None)
    return _LIB[0]


def piece_sums(x: np.ndarray, edges: list[int], compiled: bool = True) -> np.ndarray:
    """(pieces, cols): each piece's column sums, added in row order (module docstring); `compiled` False: numpy's."""
    if x.dtype != np.float64 or x.ndim != 2:
        raise ValueError("piece_sums takes a 2-D array of float64")
    n = len(edges) - 1
    out = np.empty((n, x.shape[1]))
    fn = _function() if compiled else None
    if fn is None:
        for p in range(n):
            out[p] = np.add.accumulate(x[edges[p] : edges[p + 1]], axis=0)[-1]
        return out
    e = np.asarray(edges, dtype=np.int64)
    rs, cs = (st // x.itemsize for st in x.strides)
    fn(x.ctypes.data, x.shape[1], rs, cs, e.ctypes.data, n, out.ctypes.data)
    return out
