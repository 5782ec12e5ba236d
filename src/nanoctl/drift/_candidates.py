"""Candidate peaks of phase-correlation surfaces and their verification by image match (Sec. III.B, paper 2).

Each block's surface (Eq. (11), paper 2) keeps its ``k`` highest local maxima (:func:`find_candidates`);
the one whose shift gives the best match of the overlapping image parts (the MSE criterion of
Sec. III.B, paper 2, or its normalised form) wins (:func:`verify_candidates`). :func:`neighbourhoods`
and :func:`parabolic` give each winner a per-block sub-pixel estimate used for screening.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from nanoctl._jit import kernel

__all__ = ["find_candidates", "verify_candidates", "neighbourhoods", "parabolic", "signed", "match_evidence",
           "verify_by_match", "MATCH_Z"]


@kernel
def find_candidates(surf, k, idx, val, stats):
    """The ``k`` highest local maxima (8-neighbourhood, periodic) of each surface, and its mean and std.

    ``idx[b, c] = (row, col)`` (-1 when fewer than ``c + 1`` maxima), ``val[b, c]`` the peak heights,
    ``stats[b] = (mean, std)``.
    """
    nb, ny, nx = surf.shape
    for b in range(nb):
        s, s2 = _sum_sumsq(surf[b])
        n = ny * nx
        mean = s / n
        var = s2 / n - mean * mean
        stats[b, 0] = mean
        stats[b, 1] = np.sqrt(var) if var > 0 else 0.0
        for c in range(k):
            idx[b, c, 0] = -1
            idx[b, c, 1] = -1
            val[b, c] = -np.inf
        thr = -np.inf  # the k-th highest peak so far, as a scalar (not re-read from val)
        for i in range(ny):
            if _row_max(surf[b, i]) <= thr:
                continue  # no value of the row passes the first test below: the same result without the scan
            im = i - 1 if i > 0 else ny - 1
            ip = i + 1 if i < ny - 1 else 0
            for j in range(nx):
                v = surf[b, i, j]
                if v <= thr:
                    continue
                jm = j - 1 if j > 0 else nx - 1
                jp = j + 1 if j < nx - 1 else 0
                # strict on the "earlier" neighbours, non-strict on the later ones: plateaus give one peak
                if not (v > surf[b, im, jm] and v > surf[b, im, j] and v > surf[b, im, jp] and v > surf[b, i, jm]
                        and v >= surf[b, i, jp] and v >= surf[b, ip, jm] and v >= surf[b, ip, j]
                        and v >= surf[b, ip, jp]):
                    continue
                # insert into the sorted top-k
                c = k - 1
                while c > 0 and val[b, c - 1] < v:
                    val[b, c] = val[b, c - 1]
                    idx[b, c, 0] = idx[b, c - 1, 0]
                    idx[b, c, 1] = idx[b, c - 1, 1]
                    c -= 1
                val[b, c] = v
                idx[b, c, 0] = i
                idx[b, c, 1] = j
                thr = val[b, k - 1]
    return idx


@kernel
def _row_max(row):
    """Maximum of a 1-D array (four independent running maxima, so the compare chain is not one long dependency)."""
    n = row.shape[0]
    m0 = m1 = m2 = m3 = -np.inf
    j = 0
    while j + 4 <= n:
        m0 = max(m0, row[j])
        m1 = max(m1, row[j + 1])
        m2 = max(m2, row[j + 2])
        m3 = max(m3, row[j + 3])
        j += 4
    while j < n:
        m0 = max(m0, row[j])
        j += 1
    return max(max(m0, m1), max(m2, m3))


@kernel
def _sum_sumsq(a):
    """Sum and sum of squares of a 2-D array in float64 (per column over the rows, then over the columns)."""
    ny, nx = a.shape
    cs = np.zeros(nx)
    cq = np.zeros(nx)
    for i in range(ny):
        row = a[i]
        for j in range(nx):
            u = np.float64(row[j])
            cs[j] += u  # column sums: independent adds, they vectorise
            cq[j] += u * u
    s = 0.0
    q = 0.0
    for j in range(nx):
        s += cs[j]
        q += cq[j]
    return s, q


@kernel
def verify_candidates(prev, cur, r0s, c0s, by, bx, shifts, ok, normalised, score, overlap):
    """Image match of each candidate shift over the overlapping part of a block (MSE criterion, Sec. III.B, paper 2).

    For block ``b`` (region ``cur[r0:r0+by, c0:c0+bx]``) and candidate ``d = shifts[b, c]``,
    compares ``cur[y, x]`` with ``prev[y - d_y, x - d_x]`` where that lies inside ``prev``.
    ``overlap[b, c]`` is the fraction of the block that overlaps; ``score[b, c]`` is the MSE
    (``normalised=False``, as printed) or the MSE of the zero-mean, unit-variance parts,
    ``2 (1 - NCC)`` (``normalised=True``); ``inf`` where ``ok[b, c]`` is False or nothing overlaps.
    """
    R, C = prev.shape
    nb, k = ok.shape
    cs = np.empty(bx)
    cp = np.empty(bx)
    css = np.empty(bx)
    cpp = np.empty(bx)
    csp = np.empty(bx)
    for b in range(nb):
        # the sums over the current frame's part depend only on the overlap rectangle, which is the whole block
        # for most candidates: kept from the last candidate with the same rectangle (the same sums)
        ly0 = ly1 = lx0 = lx1 = -1
        la = laa = 0.0
        for c in range(k):
            score[b, c] = np.inf
            overlap[b, c] = 0.0
            if not ok[b, c]:
                continue
            dy = shifts[b, c, 0]
            dx = shifts[b, c, 1]
            # the overlap is a rectangle: rows y with 0 <= y - dy < R, columns x with 0 <= x - dx < C
            y0 = max(r0s[b], dy)
            y1 = min(r0s[b] + by, R + dy)
            x0 = max(c0s[b], dx)
            x1 = min(c0s[b] + bx, C + dx)
            n = max(0, y1 - y0) * max(0, x1 - x0)
            w = max(0, x1 - x0)
            # sums per column over the rows (independent adds: they vectorise), then over the columns
            same = y0 == ly0 and y1 == ly1 and x0 == lx0 and x1 == lx1
            cp[:w] = 0.0
            cpp[:w] = 0.0
            csp[:w] = 0.0
            if same:
                for y in range(y0, y1):
                    cr = cur[y, x0:x1]  # views: no negative-index checks in the loops below
                    pr = prev[y - dy, x0 - dx:x1 - dx]
                    for x in range(w):
                        a = np.float64(cr[x])
                        p = np.float64(pr[x])
                        cp[x] += p
                        cpp[x] += p * p
                        csp[x] += a * p
            else:
                cs[:w] = 0.0
                css[:w] = 0.0
                for y in range(y0, y1):
                    cr = cur[y, x0:x1]
                    pr = prev[y - dy, x0 - dx:x1 - dx]
                    for x in range(w):
                        a = np.float64(cr[x])
                        p = np.float64(pr[x])
                        cs[x] += a
                        cp[x] += p
                        css[x] += a * a
                        cpp[x] += p * p
                        csp[x] += a * p
            sa = 0.0
            sb = 0.0
            saa = 0.0
            sbb = 0.0
            sab = 0.0
            for x in range(w):
                sb += cp[x]
                sbb += cpp[x]
                sab += csp[x]
            if same:
                sa = la
                saa = laa
            else:
                for x in range(w):
                    sa += cs[x]
                    saa += css[x]
                ly0, ly1, lx0, lx1 = y0, y1, x0, x1
                la, laa = sa, saa
            overlap[b, c] = n / (by * bx)
            if n < 2:
                continue
            if normalised:
                va = saa - sa * sa / n
                vb = sbb - sb * sb / n
                if va <= 0.0 or vb <= 0.0:
                    continue
                ncc = (sab - sa * sb / n) / np.sqrt(va * vb)
                score[b, c] = 2.0 * (1.0 - ncc)
            else:
                score[b, c] = (saa - 2.0 * sab + sbb) / n  # MSE of the overlapping parts
    return score


@kernel
def neighbourhoods(surf, idx, out):
    """``out[b, c]``: the 3 x 3 values (periodic) around candidate ``idx[b, c]`` of surface ``b`` (index clipped)."""
    nb, ny, nx = surf.shape
    k = idx.shape[1]
    for b in range(nb):
        for c in range(k):
            i = min(max(idx[b, c, 0], 0), ny - 1)
            j = min(max(idx[b, c, 1], 0), nx - 1)
            for u in range(3):
                for v in range(3):
                    out[b, c, u, v] = surf[b, (i + u - 1) % ny, (j + v - 1) % nx]
    return out


def signed(i: NDArray[np.int64], n: int) -> NDArray[np.int64]:
    """Peak index -> signed shift in ``[-n // 2, (n - 1) // 2]``."""
    return np.where(i < (n + 1) // 2, i, i - n)


def parabolic(nbh: NDArray[np.float64]) -> NDArray[np.float64]:
    """Sub-pixel offset of each block's peak from a 3-point parabola per axis (``nbh``: its 3 x 3 neighbourhood)."""
    c0 = nbh[:, 1, 1]
    out = np.zeros((nbh.shape[0], 2))
    for ax, (m, p) in enumerate([(nbh[:, 0, 1], nbh[:, 2, 1]), (nbh[:, 1, 0], nbh[:, 1, 2])]):
        den = m - 2 * c0 + p
        with np.errstate(divide="ignore", invalid="ignore"):
            d = np.where(den < 0, 0.5 * (m - p) / den, 0.0)
        out[:, ax] = np.clip(d, -0.5, 0.5)
    return out


@kernel
def match_evidence(prev, cur, dy, dx, T, r0s, c0s, by, bx, pos, neg, cnt, nneg):
    """Local correlation of ``cur`` and ``prev`` moved by the integer shift ``(dy, dx)``, summed per block core.

    For each pixel of block ``b``'s core (``cur[r0:r0+by, c0:c0+bx]``) inside the overlap, the correlation over
    the ``T x T`` window about it (clipped to the overlap; box sums of integral images),
    ``rho = 2 sum(a p) / sum(a^2 + p^2)`` with ``a = cur[y, x]``, ``p = prev[y - dy, x - dx]``, adds ``rho^2`` to
    ``pos[b]`` (``rho > 0``) or to ``neg[b]`` (``rho < 0``; ``nneg[b]`` counts those pixels); ``cnt[b]``
    counts all. Returns the number of pixels evaluated.
    """
    R, C = prev.shape
    y0 = max(0, dy)
    y1 = min(R, R + dy)
    x0 = max(0, dx)
    x1 = min(C, C + dx)
    h = y1 - y0
    w = x1 - x0
    nb = r0s.shape[0]
    for b in range(nb):
        pos[b] = 0.0
        neg[b] = 0.0
        cnt[b] = 0.0
        nneg[b] = 0.0
    if h < 2 or w < 2:
        return 0.0
    # integral images over the overlap: S[i, j] = sum of the products in rows < i and columns < j
    Sab = np.zeros((h + 1, w + 1))
    Sden = np.zeros((h + 1, w + 1))
    for i in range(h):
        cr = cur[y0 + i, x0:x1]
        pr = prev[y0 + i - dy, x0 - dx:x1 - dx]
        ra = 0.0
        rd = 0.0
        for j in range(w):
            a = np.float64(cr[j])
            p = np.float64(pr[j])
            ra += a * p
            rd += a * a + p * p
            Sab[i + 1, j + 1] = Sab[i, j + 1] + ra
            Sden[i + 1, j + 1] = Sden[i, j + 1] + rd
    hh = T // 2
    total = 0.0
    for b in range(nb):
        ya = max(r0s[b], y0)
        yb = min(r0s[b] + by, y1)
        xa = max(c0s[b], x0)
        xb = min(c0s[b] + bx, x1)
        sp = 0.0
        sn = 0.0
        n = 0.0
        nn = 0.0
        for y in range(ya, yb):
            u0 = max(0, y - y0 - hh)
            u1 = min(h, y - y0 - hh + T)
            for x in range(xa, xb):
                v0 = max(0, x - x0 - hh)
                v1 = min(w, x - x0 - hh + T)
                sd = Sden[u1, v1] - Sden[u0, v1] - Sden[u1, v0] + Sden[u0, v0]
                if not sd > 0.0:
                    continue
                r = 2.0 * (Sab[u1, v1] - Sab[u0, v1] - Sab[u1, v0] + Sab[u0, v0]) / sd
                if r > 0.0:
                    sp += r * r
                else:
                    sn += r * r
                    nn += 1.0
                n += 1.0
        pos[b] = sp
        neg[b] = sn
        cnt[b] = n
        nneg[b] = nn
        total += n
    return total


#: z-score of the per-block match test of :func:`verify_by_match` (a one-sided 4-sigma test of the symmetric null)
MATCH_Z = 4.0


def _evidence(prev, cur, d, r0s, c0s, block, window, z, bufs):
    """``M`` of the integer shift ``d`` over all block cores and the blocks that match there (see
    :func:`verify_by_match`)."""
    pos, neg, cnt, nneg = bufs
    if not match_evidence(prev, cur, int(d[0]), int(d[1]), int(window), r0s, c0s, int(block[0]), int(block[1]),
                          pos, neg, cnt, nneg) > 0:
        return -np.inf, np.zeros(r0s.shape[0], dtype=bool)
    sigma2 = neg.sum() / max(nneg.sum(), 1.0)  # E[rho^2 | rho < 0]: the null's variance
    ok = cnt > 0
    c = np.where(ok, cnt, 1.0)
    # one-sided z-sigma test of M_b against the null spread sigma^2 sqrt(3 / n_w), n_w = n / T^2 windows
    matched = ok & ((pos - neg) / c > z * sigma2 * np.sqrt(3.0 * window * window / c))
    return float((pos.sum() - neg.sum()) / cnt.sum()), matched


def verify_by_match(prev: NDArray[np.float32], cur: NDArray[np.float32], cands: list[tuple[int, int]],
                    r0s: NDArray[np.int64], c0s: NDArray[np.int64], block: tuple[int, int], window: int, *,
                    climb: bool = False, z: float = MATCH_Z
                    ) -> tuple[tuple[int, int] | None, NDArray[np.bool_], float]:
    """The integer shift among ``cands`` at which most of the image matches, and the blocks that match there.

    Beyond the paper. The local correlation ``rho`` over ``T x T`` windows (:func:`match_evidence`) is ``rho > 0``
    where the content only moved and symmetric about 0 where it is unrelated (new content, or a lattice moved by
    the wrong period, which meets as many anti-phase as in-phase pieces). The evidence of a shift is

        M = mean(rho^2 [rho > 0]) - mean(rho^2 [rho < 0])

    (0 under that null; otherwise about the matched fraction of the area, weighted by ``rho^2``); the candidate
    with the largest ``M`` over all block cores wins (``climb``: then moved to the local maximum of ``M`` over the
    8 neighbours, step by step, at most 8 steps). A block matches there when its own ``M_b`` passes a one-sided
    ``z``-sigma test of the null: per independent window ``rho^2 sign(rho)`` has mean 0 and variance
    ``E[rho^4] = 3 sigma^4`` for ``rho ~ N(0, sigma^2)``, so over ``n_w = n / T^2`` windows ``M_b`` spreads by
    ``sigma^2 sqrt(3 / n_w)``; ``sigma^2 = E[rho^2 | rho < 0]`` is measured on the negative values of the whole
    image at that shift (which content that only moved hardly ever gives).

    Returns
    -------
    best : (int, int) or None
        The winning shift [px] (None when no candidate overlaps).
    matched : ndarray of bool, shape (n_blocks,)
        The blocks that match there.
    evidence : float
        Its ``M``.
    """
    nb = r0s.shape[0]
    bufs = tuple(np.empty(nb) for _ in range(4))
    seen: dict[tuple[int, int], tuple[float, NDArray[np.bool_]]] = {}

    def score(d):
        if d not in seen:
            seen[d] = _evidence(prev, cur, d, r0s, c0s, block, window, z, bufs)
        return seen[d][0]

    best = max(((int(a), int(b)) for a, b in cands), key=score, default=None)
    if best is None or not np.isfinite(seen[best][0]):
        return None, np.zeros(nb, dtype=bool), -np.inf
    for _ in range(8 if climb else 0):  # a start on the coarse stage's grid is at most a few pixels off
        nxt = max(((best[0] + u, best[1] + v) for u in (-1, 0, 1) for v in (-1, 0, 1)), key=score)
        if not score(nxt) > score(best):
            break
        best = nxt
    return best, seen[best][1], seen[best][0]
