"""Banded LU factorization with partial pivoting, and its solve, as compiled kernels, in band storage.

The iteration matrices here are reused for many solves (modified Newton), so the factors are kept (and
travel with the integrator state). A chain of beam elements couples only neighbouring coordinates: with
``kl`` sub- and ``ku`` super-diagonals, elimination touches only the band (rows k..k+kl, columns
k..k+kl+ku, which holds every fill-in of partial pivoting), so a factorization costs O(n kl (kl + ku))
and its storage O(n (2 kl + ku + 1)). The storage is by rows, w = ``band_columns(n, kl, ku)`` =
min(n, 2 kl + ku + 1) columns of them: row i holds the columns band_first(i) .. band_first(i) + w - 1 of
the matrix, band_first(i) = i - kl clipped to 0 .. n - w (A[i, j] sits in AB[i, j - band_first(i)]), so
that the elimination's and the solve's inner loops run along contiguous memory (LAPACK's gbtrf layout,
transposed), every stored column lies inside the matrix, and a small matrix whose band covers it is
stored dense (w = n, band_first = 0). Each row holds its columns i - kl .. i + kl + ku that lie in the
matrix (the last kl of them for the fill-in); the multipliers of column k stay in column k, and the solve
applies the row interchanges as it goes.
An iteration matrix and its factors carry one column more (``factor_columns``): the matrix's diagonal.
``kl = ku = n - 1`` is the dense case. A singular or non-finite matrix is a status, never an exception.
The arithmetic is the dense band-limited elimination's, operation for operation (the same bits). The
loops index the storage directly with unsigned column indices (no row slices), so that the compiled
loops neither make array views nor check for negative indices, which would keep them from vectorising.
"""
import numpy as np

from .jit import njit


@njit(inline='always')
def band_columns(n, kl, ku):
    """The columns of the band storage of an n x n matrix with kl sub- and ku super-diagonals (fill-in
    included): 2 kl + ku + 1, at most n."""
    return min(n, 2 * kl + ku + 1)


@njit(inline='always')
def factor_columns(n, kl, ku):
    """The columns of the storage of an iteration matrix and its factors: the band's (``band_columns``) and
    one more, which holds the matrix's diagonal as it was before factoring (``lu_factor`` and ``lu_solve``
    never touch it; it stays with the row, whatever the pivoting)."""
    return band_columns(n, kl, ku) + 1


@njit(inline='always')
def band_first(i, n, kl, w):
    """The first column of the matrix that row i of its band storage (w columns) holds."""
    return min(max(0, i - kl), n - w)


@njit(inline='always')
def band_index(i, j, n, kl, w):
    """Where A[i, j] sits in row i of the band storage (w columns): AB[i, band_index(i, j, n, kl, w)]."""
    return j - band_first(i, n, kl, w)


@njit(refcounts=False)
def band_zero(AB):
    for r in range(AB.shape[0]):
        for c in range(AB.shape[1]):
            AB[r, c] = 0.0


@njit(refcounts=False)
def lu_factor(AB, piv, kl, ku):
    """Factor the band matrix AB (n, band_columns(n, kl, ku) or more columns) in place. Returns False if it
    is singular or not finite."""
    n = AB.shape[0]
    w = band_columns(n, kl, ku)
    kv = kl + ku
    scale = 0.0
    for i in range(n):
        lo = band_first(i, n, kl, w)
        for j in range(max(0, i - kl), min(n, i + ku + 1)):
            x = abs(AB[i, np.uint64(j - lo)])
            if not x < np.inf:
                return False
            if x > scale:
                scale = x
    tiny = scale * 1e-300 if scale > 0 else 1e-300
    for k in range(n):
        last_row = min(n - 1, k + kl)
        last_col = min(n - 1, k + kv)
        ck = k - band_first(k, n, kl, w)                      # column k of row k
        p = k
        cp = ck                                               # column k of row p
        big = abs(AB[k, np.uint64(ck)])
        for i in range(k + 1, last_row + 1):
            ci = k - band_first(i, n, kl, w)
            x = abs(AB[np.uint64(i), np.uint64(ci)])
            if x > big:
                big = x
                p = i
                cp = ci
        piv[k] = p
        if big <= tiny:
            return False
        width = last_col - k                                  # columns k + 1 .. last_col
        if p != k:
            for c in range(width + 1):
                u, v = np.uint64(ck + c), np.uint64(cp + c)
                AB[k, u], AB[p, v] = AB[p, v], AB[k, u]
        inv = 1.0 / AB[k, np.uint64(ck)]
        for i in range(k + 1, last_row + 1):
            ci = k - band_first(i, n, kl, w)
            f = AB[np.uint64(i), np.uint64(ci)] * inv
            AB[np.uint64(i), np.uint64(ci)] = f
            if f != 0.0:
                for c in range(1, width + 1):
                    AB[np.uint64(i), np.uint64(ci + c)] -= f * AB[np.uint64(k), np.uint64(ck + c)]
    return True


@njit(refcounts=False)
def lu_solve(AB, piv, b, x, kl, ku):
    """x = A^-1 b from the factors of ``lu_factor`` (b is not changed; x may not alias b)."""
    n = AB.shape[0]
    w = band_columns(n, kl, ku)
    kv = kl + ku
    for i in range(n):
        x[i] = b[i]
    for k in range(n):
        p = piv[k]
        if p != k:
            x[k], x[p] = x[p], x[k]
        xk = x[k]
        if xk != 0.0:
            # column k of rows k + 1 .. last - 1, by where their storage starts (band_first): 0, i - kl, n - w
            last = min(n, k + kl + 1)
            i = k + 1
            while i < last and i <= kl:
                x[np.uint64(i)] -= AB[np.uint64(i), np.uint64(k)] * xk
                i += 1
            while i < last and i - kl < n - w:
                x[np.uint64(i)] -= AB[np.uint64(i), np.uint64(k + kl - i)] * xk
                i += 1
            while i < last:
                x[np.uint64(i)] -= AB[np.uint64(i), np.uint64(k - n + w)] * xk
                i += 1
    for i in range(n - 1, -1, -1):
        s = x[i]
        ci = i - band_first(i, n, kl, w)                      # column i of row i
        for c in range(min(n, i + kv + 1) - i - 1):          # columns i + 1 ..
            s -= AB[np.uint64(i), np.uint64(ci + 1 + c)] * x[np.uint64(i + 1 + c)]
        x[i] = s / AB[i, np.uint64(ci)]


@njit
def band_from_dense(A, pos, kl, ku, AB):
    """AB = the band storage of a matrix whose leading block is A (k, k), k <= AB.shape[0] (the rest zero),
    with its rows and columns at pos (natural index i at pos[i]); entries outside the band are dropped (the
    caller knows they are zero)."""
    band_zero(AB)
    n = AB.shape[0]
    w = band_columns(n, kl, ku)
    for i in range(A.shape[0]):
        for j in range(A.shape[0]):
            d = pos[i] - pos[j]
            if -ku <= d <= kl:
                AB[pos[i], band_index(pos[i], pos[j], n, kl, w)] = A[i, j]


def band_to_dense(AB, pos, kl, ku, nz):
    """The leading nz x nz block of the matrix whose band storage (rows and columns at pos) is AB, dense in
    the natural order (for analysis from Python; O(nz^2) memory)."""
    n = AB.shape[0]
    w = band_columns(n, kl, ku)
    p = np.asarray(pos[:nz])
    d = p[:, None] - p[None, :]
    inside = (d >= -ku) & (d <= kl)
    out = np.zeros((nz, nz))
    i, j = np.nonzero(inside)
    first = np.minimum(np.maximum(0, p[i] - kl), n - w)          # band_first of each row, vectorised
    out[i, j] = AB[p[i], p[j] - first]
    return out


def bandwidths(rows, cols):
    """(kl, ku) of a sparsity pattern given by its nonzeros (rows[k], cols[k]): the sub- and super-diagonals
    that hold them."""
    rows, cols = np.asarray(rows, dtype=np.int64), np.asarray(cols, dtype=np.int64)
    if rows.size == 0:
        return 0, 0
    return int(max(0, (rows - cols).max())), int(max(0, (cols - rows).max()))


def distinct(keys):
    """(the distinct values of the integer array ``keys``, ascending; where each of ``keys`` is among them),
    as np.unique(keys, return_inverse=True) but without numpy.ma (which the FMUs' frozen builder leaves out)."""
    keys = np.asarray(keys, dtype=np.int64)
    order = np.argsort(keys, kind="stable")
    ordered = keys[order]
    first = np.ones(ordered.size, dtype=bool)
    first[1:] = ordered[1:] != ordered[:-1]
    where = np.empty(keys.size, dtype=np.int64)
    where[order] = np.cumsum(first) - 1
    return ordered[first], where


def adjacency(n, rows, cols):
    """The symmetric pattern of the nonzeros (rows[k], cols[k]) of an n x n matrix, diagonal included, as
    CSR (ptr, neighbours ascending)."""
    r = np.concatenate([np.asarray(rows, dtype=np.int64), np.asarray(cols, dtype=np.int64), np.arange(n)])
    c = np.concatenate([np.asarray(cols, dtype=np.int64), np.asarray(rows, dtype=np.int64), np.arange(n)])
    keys, _ = distinct(r * n + c)
    r, c = keys // n, keys % n
    return np.searchsorted(r, np.arange(n + 1)).astype(np.int64), c.astype(np.int64)


def reverse_cuthill_mckee(ptr, neighbours):
    """The reverse Cuthill-McKee order of a symmetric pattern (CSR: ``adjacency``): breadth-first from a
    node of least degree, neighbours by ascending degree, each connected part in turn, reversed. Returns
    the order (new position -> old index)."""
    n = ptr.size - 1
    degree = np.diff(ptr)
    seen = np.zeros(n, dtype=bool)
    order = []
    for start in np.argsort(degree, kind="stable"):
        if seen[start]:
            continue
        seen[start] = True
        queue = [int(start)]
        head = 0
        while head < len(queue):
            node = queue[head]
            head += 1
            near = neighbours[ptr[node]:ptr[node + 1]]
            near = near[~seen[near]]
            for nb in near[np.argsort(degree[near], kind="stable")]:
                seen[nb] = True
                queue.append(int(nb))
        order.extend(queue)
    return np.array(order[::-1], dtype=np.int64)
