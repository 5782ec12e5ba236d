"""Globally consistent drift from pairwise measurements: weighted least squares over the graph of frame pairs.

Each measured pair ``(i, j)`` gives ``m_ij ~ d_j - d_i`` [px] with weight ``w_ij`` (its number of inlier
blocks: the variance of a mean over ``n`` blocks goes as ``1 / n``). The drifts of the frames connected
to the origin solve

    min_d  sum_ij w_ij |d_j - d_i - m_ij|^2,   d_origin = 0

(the normal equations are a weighted graph Laplacian, as in image mosaicking [1]_). Frames not
connected to the origin get no number. An edge whose residual ``|m_ij - (d_j - d_i)|`` exceeds
``max_disagreement_px`` is removed (the least supported first, i.e. the one with the smallest weight, then
the largest residual; then the system is solved again); its later frame
is flagged when fewer than two other measurements remain to tie it to the rest (one against one: its
measurements disagree), so it gets no number and its other edges are dropped too. Each frame's residual is the weighted RMS residual of its edges (NaN with one edge:
nothing to compare).

References
----------
.. [1] R. Szeliski, "Image alignment and stitching: a tutorial", Found. Trends Comput. Graph. Vis. 2(1),
   1-104 (2006), Sec. 5.1 (global alignment). DOI 10.1561/0600000009.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse
import scipy.sparse.csgraph
import scipy.sparse.linalg
from numpy.typing import NDArray

__all__ = ["GraphSolution", "solve_graph"]


@dataclass(frozen=True, slots=True)
class GraphSolution:
    """Drift of every frame from the pairwise measurements.

    What :func:`solve_graph` returns: the drifts, how well each frame's measurements agree, and which were used.

    Attributes
    ----------
    drift : ndarray, shape (K, 2)  [px]
        ``(dy, dx)`` relative to the origin; NaN for frames not connected to it or flagged.
    residual : ndarray, shape (K,)  [px]
        Weighted RMS residual of each frame's kept edges (NaN with fewer than two).
    flagged : ndarray of bool, shape (K,)
        Frames whose measurements disagree.
    origin : int
        The frame whose drift is 0 (the earliest frame of the largest connected group); -1 without edges.
    kept : ndarray of bool, shape (n_edges,)
        The edges used.
    """

    drift: NDArray[np.float64]
    residual: NDArray[np.float64]
    flagged: NDArray[np.bool_]
    origin: int
    kept: NDArray[np.bool_]


def _components(K: int, ii: NDArray[np.int64], jj: NDArray[np.int64]) -> NDArray[np.int64]:
    """Connected-component label of each frame (-1 for frames without edges)."""
    if ii.size == 0:
        return np.full(K, -1, dtype=np.int64)
    g = scipy.sparse.coo_matrix((np.ones(ii.size), (ii, jj)), shape=(K, K))
    _, lab = scipy.sparse.csgraph.connected_components(g, directed=False)
    has = np.zeros(K, dtype=bool)
    has[ii] = True
    has[jj] = True
    return np.where(has, lab, -1).astype(np.int64)


def _solve(K: int, ii, jj, m, w, origin: int, members: NDArray[np.bool_]) -> NDArray[np.float64]:
    """Weighted least squares for the frames in ``members`` (all connected to ``origin``), ``d_origin = 0``."""
    idx = np.full(K, -1, dtype=np.int64)
    free = np.nonzero(members)[0]
    free = free[free != origin]
    idx[free] = np.arange(free.size)
    d = np.full((K, 2), np.nan)
    d[origin] = 0.0
    if free.size == 0:
        return d
    n = free.size
    # normal equations L x = b of sum w (x_j - x_i - m)^2: L the weighted Laplacian without the origin's row
    ia, ic = idx[ii], idx[jj]
    b = np.zeros((n, 2))
    np.add.at(b, ia[ia >= 0], -(w[:, None] * m)[ia >= 0])
    np.add.at(b, ic[ic >= 0], (w[:, None] * m)[ic >= 0])
    both = (ia >= 0) & (ic >= 0)
    rows = np.concatenate([ia[ia >= 0], ic[ic >= 0], ia[both], ic[both]])
    cols = np.concatenate([ia[ia >= 0], ic[ic >= 0], ic[both], ia[both]])
    vals = np.concatenate([w[ia >= 0], w[ic >= 0], -w[both], -w[both]])
    L = scipy.sparse.csc_matrix((vals, (rows, cols)), shape=(n, n))
    x = scipy.sparse.linalg.splu(L).solve(b)
    d[free] = x
    return d


def solve_graph(K: int, edges: list[tuple[int, int, NDArray[np.float64], float]], *,
                max_disagreement_px: float = 0.5) -> GraphSolution:
    """Drift of ``K`` frames from pairwise measurements ``(i, j, m_ij, w_ij)`` (``m_ij ~ d_j - d_i`` [px]).

    Parameters
    ----------
    K : int
        Number of frames.
    edges : list of (int, int, ndarray of shape (2,), float)
        Measured pairs, ``i != j``, weight > 0.
    max_disagreement_px : float  [px]
        Largest residual an edge may keep.

    Returns
    -------
    GraphSolution

    Examples
    --------
    >>> e = [(0, 1, np.array([1.0, 0.0]), 1.0), (1, 2, np.array([1.0, 0.0]), 1.0), (0, 2, np.array([2.3, 0.0]), 1.0)]
    >>> s = solve_graph(3, e)
    >>> np.round(s.drift[:, 0], 4).tolist()  # the loop's 0.3 px closure error is shared: 1.1, 2.2
    [0.0, 1.1, 2.2]
    """
    E = len(edges)
    ii = np.array([e[0] for e in edges], dtype=np.int64)
    jj = np.array([e[1] for e in edges], dtype=np.int64)
    m = np.array([e[2] for e in edges], dtype=np.float64).reshape(E, 2)
    w = np.array([e[3] for e in edges], dtype=np.float64)
    kept = np.ones(E, dtype=bool)
    flagged = np.zeros(K, dtype=bool)
    while True:
        lab = _components(K, ii[kept], jj[kept])
        if np.all(lab < 0):
            return GraphSolution(np.full((K, 2), np.nan), np.full(K, np.nan), flagged, -1, kept)
        labels, counts = np.unique(lab[lab >= 0], return_counts=True)
        # the largest group; ties go to the earliest frame
        firsts = np.array([int(np.argmax(lab == v)) for v in labels])
        best = labels[np.lexsort((firsts, -counts))[0]]
        members = lab == best
        origin = int(np.argmax(members))
        use = kept & members[ii] & members[jj]
        d = _solve(K, ii[use], jj[use], m[use], w[use], origin, members)
        r = np.full(E, 0.0)
        r[use] = np.linalg.norm(m[use] - (d[jj[use]] - d[ii[use]]), axis=1)
        bad = np.nonzero(r > max_disagreement_px)[0]
        if bad.size == 0:
            break
        # of the edges that disagree, the least supported goes first (fewest inliers; then the largest residual):
        # artefacts such as a fixed scan pattern can make several weak measurements agree with each other
        # (ties, as in a loop of three equal measurements: the edge to the latest frame)
        worst = int(bad[np.lexsort((-np.maximum(ii, jj)[bad], -np.round(r[bad], 9), w[bad]))[0]])
        # the worst edge goes; its later frame keeps its number when at least two other measurements still
        # tie it to the rest (a majority against one), else its measurements disagree: it and its edges go
        kept[worst] = False
        f = int(max(ii[worst], jj[worst]))
        if np.sum(kept & ((ii == f) | (jj == f))) < 2:
            flagged[f] = True
            kept &= (ii != f) & (jj != f)
    wr2 = w[use] * r[use] ** 2
    num = np.bincount(ii[use], wr2, K) + np.bincount(jj[use], wr2, K)
    den = np.bincount(ii[use], w[use], K) + np.bincount(jj[use], w[use], K)
    cnt = np.bincount(ii[use], None, K) + np.bincount(jj[use], None, K)
    with np.errstate(invalid="ignore", divide="ignore"):
        res = np.where((cnt >= 2) & members, np.sqrt(num / np.where(den > 0, den, 1.0)), np.nan)
    d[~members] = np.nan
    return GraphSolution(d, res, flagged, origin, use)
