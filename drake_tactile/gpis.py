"""Gaussian process implicit surface (GPIS), paper section III, eqs. (1)-(7).

The surface is the zero level set (1) of the GP mean (2) learned from tactile
observations ``(x_i, c_i)`` with ``c = 0`` on the surface and ``c = 1`` in free
space, under the inverse-multiquadric kernel (7)::

    k(x, x') = (|x - x'|^2 + l^2)^(-1/2),      k(x, x) = 1 / l,

the constant prior mean ``m`` (1 = "space is mostly empty") and
``G = K + sigma_n^2 I``, ``b = G^-1 (Y - m)``.

Numerics
--------
* The Cholesky factor ``G = L L^T`` is kept row by row in one growable 1-D
  packed buffer (lower row-major packed, which is the same memory as upper
  column-major packed), so appending an observation writes one new row and
  costs O(n^2): one forward solve ``L c = kappa`` for the new row and one
  backward solve ``L^T b = z`` for ``b``, both with BLAS ``dtpsv`` on the
  packed buffer without copying it. ``z = L^-1 (Y - m)`` is prefix-consistent
  (row i depends on rows <= i only) and lives in the shared buffer too.
* ``copy()`` is O(1): snapshots share the buffers copy-on-write. The buffer
  object records how many rows are committed; a model appends in place only
  when that equals its own row count, otherwise it first copies the rows it
  owns into a fresh buffer. Per-model arrays (``b``, the unpacked factor) are
  read-only and replaced, never mutated. ``copy.deepcopy`` returns ``copy()``,
  which keeps Drake's abstract-state cloning cheap.
* Queries are evaluated in chunks of at most ``_CHUNK_ELEMENTS`` kernel
  entries. The mean uses one GEMM on augmented coordinates
  ``[-2q, 1, |q|^2] . [p, |p|^2 + l^2, 1]`` (coordinates are taken relative to
  the first observation to limit cancellation). The variance solves with an
  unpacked square copy of ``L`` that is built lazily once per model version.
* ``single_precision=True`` on the variance queries solves with a float32
  copy of the factor: a packed one appended row by row beside the float64
  buffer (one point: ``stpsv``, no square copy at all) and, for many points,
  a float32 square built lazily once per version: half the memory traffic
  (one point) or the arithmetic (many points) of the float64 solves. The
  solves' relative error is ~1e-6 (the factor's condition number is the
  square root of ``G``'s); the variance k(q,q) - |v|^2 loses more to
  cancellation: ~1e-5 absolute against the prior 1/l, which is a few tenths
  of a percent where thousands of points make it small. The model, its
  factor and every float64 query are unchanged by it.

Every query method accepts ``Q`` of shape ``(m, 3)`` or a single point of
shape ``(3,)``; a single point is treated as ``m = 1`` (the result keeps the
leading axis of length 1).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import solve_triangular
from scipy.linalg.blas import dtpsv, stpsv

__all__ = ["GPImplicitSurface", "fit_length_scale", "log_marginal_likelihood"]

# Upper bound on kernel-matrix entries held at once per query chunk (16 MiB).
_CHUNK_ELEMENTS = 1 << 21
# Appends of at least this many points use a blocked (level-3) update.
_BLOCK_MIN = 8
# Largest block of the blocked update (bounds the k x k Schur complement).
_BLOCK_MAX = 2048
# Smallest row capacity of a fresh buffer.
_MIN_CAPACITY = 32


def _check_positive(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return value


def _as_queries(Q) -> np.ndarray:
    """Validated query array of shape (m, 3), float64; a (3,) point -> (1, 3)."""
    q = np.asarray(Q, dtype=np.float64)
    if q.shape == (3,):
        q = q.reshape(1, 3)
    if q.ndim != 2 or q.shape[1] != 3:
        raise ValueError(f"query points must have shape (m, 3) or (3,), got {q.shape}")
    if not np.isfinite(q).all():
        raise ValueError("query points contain NaN or inf")
    return q


def _packed_offset(i: int) -> int:
    """Offset of row i of a row-major lower packed triangle."""
    return i * (i + 1) // 2


class _SharedBuffers:
    """Growable buffers shared copy-on-write between model snapshots.

    Rows ``[0, n)`` are committed; a snapshot with ``n_model == n`` may write
    rows ``>= n`` in place. ``capacity`` is the row capacity.
    """

    __slots__ = (
        "capacity",
        "n",
        "packed",
        "packed32",
        "points",
        "values",
        "aug",
        "z",
        "origin",
    )

    def __init__(self, capacity: int, origin: np.ndarray):
        self.capacity = capacity
        self.n = 0
        self.packed = np.empty(_packed_offset(capacity))  # L, row-major lower
        self.packed32 = np.empty(_packed_offset(capacity), dtype=np.float32)
        self.points = np.empty((capacity, 3))  # raw observation positions
        self.values = np.empty(capacity)  # observed c_i
        self.aug = np.empty((capacity, 5))  # [p - o, |p - o|^2 + l^2, 1]
        self.z = np.empty(capacity)  # L^-1 (Y - m)
        self.origin = origin  # (3,) coordinate origin for the GEMM trick

    def clone_prefix(self, n: int, capacity: int) -> _SharedBuffers:
        """New buffers holding copies of rows [0, n) with the given capacity."""
        new = _SharedBuffers(capacity, self.origin)
        new.packed[: _packed_offset(n)] = self.packed[: _packed_offset(n)]
        new.packed32[: _packed_offset(n)] = self.packed32[: _packed_offset(n)]
        new.points[:n] = self.points[:n]
        new.values[:n] = self.values[:n]
        new.aug[:n] = self.aug[:n]
        new.z[:n] = self.z[:n]
        new.n = n
        return new


def _readonly(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


class GPImplicitSurface:
    """GP implicit surface model with incremental Cholesky updates (section III).

    Args:
        length_scale: kernel length scale l of eq. (7) [m], > 0.
        noise_std: observation noise sigma_n [same unit as c], > 0.
        prior_mean: constant prior mean m (1 = free space).
    """

    def __init__(
        self, length_scale: float = 0.2, noise_std: float = 0.3, prior_mean: float = 1.0
    ):
        self._l = _check_positive("length_scale", length_scale)
        self._noise = _check_positive("noise_std", noise_std)
        prior_mean = float(prior_mean)
        if not math.isfinite(prior_mean):
            raise ValueError(f"prior_mean must be finite, got {prior_mean!r}")
        self._m = prior_mean
        self._l2 = self._l * self._l
        self._s2 = self._noise * self._noise
        self._buf: _SharedBuffers | None = None
        self._n = 0
        self._b = _readonly(np.zeros(0))  # G^-1 (Y - m), (n,)
        self._square: np.ndarray | None = None  # unpacked L (n, n), lazily
        self._square32: np.ndarray | None = None  # the same in float32, lazily

    # ------------------------------------------------------------------ props
    @property
    def length_scale(self) -> float:
        return self._l

    @property
    def noise_std(self) -> float:
        return self._noise

    @property
    def prior_mean(self) -> float:
        return self._m

    @property
    def num_points(self) -> int:
        return self._n

    @property
    def points(self) -> np.ndarray:
        """Observation positions, read-only view of shape (n, 3)."""
        if self._buf is None:
            return _readonly(np.zeros((0, 3)))
        return _readonly(self._buf.points[: self._n].view())

    @property
    def values(self) -> np.ndarray:
        """Observed values c_i (0 surface, 1 free space), read-only (n,)."""
        if self._buf is None:
            return _readonly(np.zeros(0))
        return _readonly(self._buf.values[: self._n].view())

    def __repr__(self) -> str:
        return (
            f"GPImplicitSurface(n={self._n}, length_scale={self._l}, "
            f"noise_std={self._noise}, prior_mean={self._m})"
        )

    # --------------------------------------------------------------- snapshots
    def copy(self) -> GPImplicitSurface:
        """O(1) snapshot sharing the buffers copy-on-write."""
        new = object.__new__(GPImplicitSurface)
        new.__dict__.update(self.__dict__)
        return new

    def __copy__(self) -> GPImplicitSurface:
        return self.copy()

    def __deepcopy__(self, memo) -> GPImplicitSurface:
        return self.copy()

    def _fork(self, extra_rows: int = 0) -> GPImplicitSurface:
        """Snapshot that owns unshared buffers with room for ``extra_rows``."""
        new = self.copy()
        if self._buf is not None:
            cap = max(self._n + extra_rows, _MIN_CAPACITY)
            new._buf = self._buf.clone_prefix(self._n, cap)
        return new

    # ------------------------------------------------------------------ update
    def add(self, points, values) -> None:
        """Append observations: points (k, 3) with values (k,), or (3,) + scalar.

        O(k n^2) for small k (one forward ``dtpsv`` per point) and level-3
        blocked for larger k; then ``b`` is refreshed by one backward solve.
        """
        p = np.asarray(points, dtype=np.float64)
        v = np.asarray(values, dtype=np.float64)
        if p.shape == (3,):
            p = p.reshape(1, 3)
            if v.ndim == 0:
                v = v.reshape(1)
        if p.ndim != 2 or p.shape[1] != 3:
            raise ValueError(f"points must have shape (k, 3) or (3,), got {p.shape}")
        if v.ndim != 1:
            raise ValueError(f"values must have shape (k,), got {v.shape}")
        if v.shape[0] != p.shape[0]:
            raise ValueError(f"got {p.shape[0]} points but {v.shape[0]} values")
        if not np.isfinite(p).all():
            raise ValueError("points contain NaN or inf")
        if not np.isfinite(v).all():
            raise ValueError("values contain NaN or inf")
        k = p.shape[0]
        if k == 0:
            return
        buf = self._writable_buffers(k, p[0])
        n = self._n
        rel = p - buf.origin
        buf.points[n : n + k] = p
        buf.values[n : n + k] = v
        buf.aug[n : n + k, :3] = rel
        buf.aug[n : n + k, 3] = np.einsum("ij,ij->i", rel, rel) + self._l2
        buf.aug[n : n + k, 4] = 1.0
        if k < _BLOCK_MIN:
            for j in range(k):
                self._append_row(buf, n + j)
        else:
            for start in range(0, k, _BLOCK_MAX):
                stop = min(k, start + _BLOCK_MAX)
                self._append_block(buf, n + start, n + stop)
        n_new = n + k
        buf.n = n_new
        self._n = n_new
        self._square = None
        self._square32 = None
        self._b = _readonly(dtpsv(n_new, buf.packed, buf.z[:n_new], lower=0, trans=0))

    def _writable_buffers(self, k: int, first_point: np.ndarray) -> _SharedBuffers:
        """Buffers this model may append k rows to in place (copy if shared)."""
        buf, n = self._buf, self._n
        if buf is None:
            buf = _SharedBuffers(max(k, _MIN_CAPACITY), first_point.copy())
        elif buf.n != n or buf.capacity < n + k:
            # Another snapshot has committed rows past ours, or we are full.
            cap = buf.capacity
            if buf.n == n:
                cap = max(n + k, int(cap * math.sqrt(2.0)) + 1)  # packed size x2
            else:
                cap = max(n + k, cap)
            buf = buf.clone_prefix(n, cap)
        self._buf = buf
        return buf

    def _append_row(self, buf: _SharedBuffers, i: int) -> None:
        """Cholesky row i of G from rows [0, i): one forward packed solve."""
        off = _packed_offset(i)
        resid = buf.values[i] - self._m
        if i == 0:
            d = math.sqrt(1.0 / self._l + self._s2)
            buf.packed[0] = d
            buf.packed32[0] = d
            buf.z[0] = resid / d
            return
        diff = buf.points[:i] - buf.points[i]
        kappa = 1.0 / np.sqrt(np.einsum("ij,ij->i", diff, diff) + self._l2)
        c = dtpsv(i, buf.packed, kappa, lower=0, trans=1)  # L c = kappa
        # Schur complement >= sigma_n^2 in exact arithmetic.
        d = math.sqrt(max(1.0 / self._l + self._s2 - float(c @ c), self._s2))
        buf.packed[off : off + i] = c
        buf.packed[off + i] = d
        buf.packed32[off : off + i + 1] = buf.packed[off : off + i + 1]
        buf.z[i] = (resid - float(c @ buf.z[:i])) / d

    def _append_block(self, buf: _SharedBuffers, n: int, stop: int) -> None:
        """Rows [n, stop) of the factor by a blocked (level-3) update."""
        k = stop - n
        new = buf.aug[n:stop, :3]
        S = self._kernel(new, new)
        S[np.diag_indices(k)] = 1.0 / self._l + self._s2
        r = buf.values[n:stop] - self._m
        if n > 0:
            old = buf.aug[:n, :3]
            B = self._kernel(old, new)  # (n, k)
            Lsq = _unpack(buf.packed, n)
            C = solve_triangular(Lsq, B, lower=True, check_finite=False)
            del Lsq
            S -= C.T @ C
            r = r - C.T @ buf.z[:n]
        L22 = np.linalg.cholesky(S)
        buf.z[n:stop] = solve_triangular(L22, r, lower=True, check_finite=False)
        for j in range(k):
            off = _packed_offset(n + j)
            if n > 0:
                buf.packed[off : off + n] = C[:, j]
            buf.packed[off + n : off + n + j + 1] = L22[j, : j + 1]
            buf.packed32[off : off + n + j + 1] = buf.packed[off : off + n + j + 1]

    def _kernel(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """Kernel matrix (7) between centred point sets A (a, 3), B (b, 3)."""
        d2 = (
            np.einsum("ij,ij->i", A, A)[:, None]
            + np.einsum("ij,ij->i", B, B)[None]
            - 2.0 * (A @ B.T)
        )
        np.maximum(d2, 0.0, out=d2)
        d2 += self._l2
        np.sqrt(d2, out=d2)
        return np.reciprocal(d2, out=d2)

    # -------------------------------------------------------------- internals
    def _chunks(self, m: int, per_point: int = 1):
        step = max(1, _CHUNK_ELEMENTS // max(1, self._n * per_point))
        for start in range(0, m, step):
            yield start, min(m, start + step)

    def _kappa(self, rel: np.ndarray, dtype=np.float64) -> np.ndarray:
        """Kernel rows kappa(q)^T for centred queries rel (c, 3) -> (c, n)."""
        qa = np.empty((rel.shape[0], 5), dtype=dtype)
        qa[:, :3] = -2.0 * rel
        qa[:, 3] = 1.0
        qa[:, 4] = np.einsum("ij,ij->i", rel, rel)
        pa = self._buf.aug[: self._n]
        if dtype != np.float64:
            pa = pa.astype(dtype)
        D = qa @ pa.T  # |q - p|^2 + l^2
        np.maximum(D, self._l2, out=D)  # exact value is >= l^2
        np.sqrt(D, out=D)
        return np.reciprocal(D, out=D)

    def _square_factor(self, single_precision: bool = False) -> np.ndarray:
        """Unpacked L as a (n, n) C-ordered read-only array, cached per version
        (float32 from the float32 packed copy when ``single_precision``)."""
        if single_precision:
            if self._square32 is None:
                self._square32 = _readonly(_unpack(self._buf.packed32, self._n))
            return self._square32
        if self._square is None:
            self._square = _readonly(_unpack(self._buf.packed, self._n))
        return self._square

    @property
    def nbytes(self) -> int:
        """Bytes of the arrays this model holds: the buffers (shared with its
        snapshots; the packed Cholesky factor, O(capacity^2), and the
        O(capacity) rows) and the unpacked factors cached for queries, O(n^2)."""
        b = self._buf
        if b is None:
            return 0
        arrays = [b.packed, b.packed32, b.points, b.values, b.aug, b.z, self._b]
        for square in (self._square, self._square32):
            if square is not None:
                arrays.append(square)
        return sum(a.nbytes for a in arrays)

    @property
    def written_nbytes(self) -> int:
        """Bytes of :attr:`nbytes` that hold this model's data: the first
        n(n+1)/2 entries of the packed factors, the first n rows of the
        row buffers and the cached square factors. The rest of the capacity
        is allocated but not yet written, so the OS has not made it resident
        (what a memory reading should be compared with)."""
        b = self._buf
        if b is None:
            return 0
        n = self._n
        total = _packed_offset(n) * (b.packed.itemsize + b.packed32.itemsize)
        total += sum(a[:n].nbytes for a in (b.points, b.values, b.aug, b.z))
        total += self._b.nbytes
        for square in (self._square, self._square32):
            if square is not None:
                total += square.nbytes
        return int(total)

    def log_marginal_likelihood(self) -> float:
        """log p(Y | X) of the model's data (Rasmussen and Williams, eq. 2.30):

            -1/2 (Y - m)^T G^-1 (Y - m) - 1/2 log |G| - n/2 log(2 pi),

        from the factor G = L L^T and z = L^-1 (Y - m) the model keeps:
        -1/2 |z|^2 - sum_i log L_ii - n/2 log(2 pi). 0 for an empty model.
        """
        n = self._n
        if n == 0:
            return 0.0
        i = np.arange(n)
        diagonal = self._buf.packed[i * (i + 3) // 2]  # L_ii, row-major packed
        z = self._buf.z[:n]
        return float(
            -0.5 * (z @ z) - np.log(diagonal).sum() - 0.5 * n * math.log(2.0 * math.pi)
        )

    def condition_number(self) -> float:
        """The 2-norm condition number of K + sigma^2 I (eq. 3's matrix):
        (largest / smallest singular value of its Cholesky factor)^2; 1.0
        without points. O(n^3): for reports, not for the loop."""
        if self._n == 0:
            return 1.0
        s = np.linalg.svd(self._square_factor(), compute_uv=False)
        return float((s[0] / s[-1]) ** 2)

    def _rel(self, q: np.ndarray) -> np.ndarray:
        return q - self._buf.origin

    # ---------------------------------------------------------------- queries
    def mean(self, Q, *, single_precision: bool = False) -> np.ndarray:
        """GP mean mu_F(q) = m + kappa(q)^T b, eq. (2). Q (m, 3) -> (m,).

        ``single_precision=True`` evaluates the kernel in float32 (relative
        error ~1e-6, about 2x faster); meant for surface extraction.
        """
        q = _as_queries(Q)
        out = np.full(q.shape[0], self._m)
        if self._n == 0:
            return out
        rel = self._rel(q)
        dtype = np.float32 if single_precision else np.float64
        b = self._b.astype(dtype) if single_precision else self._b
        for s, e in self._chunks(q.shape[0]):
            out[s:e] += self._kappa(rel[s:e], dtype) @ b
        return out

    def variance(self, Q, *, single_precision: bool = False) -> np.ndarray:
        """GP variance k(q,q) - kappa^T G^-1 kappa, eq. (3). Q (m, 3) -> (m,).

        ``single_precision=True`` solves with the float32 factor (see the
        module docstring): about 2x faster, ~1e-5 absolute error.
        """
        return self._variance_terms(_as_queries(Q), single_precision, False)[0]

    def variance_gradient(self, Q, *, single_precision: bool = False) -> np.ndarray:
        """Gradient of the variance, eq. (6). Q (m, 3) -> (m, 3).

        dk(q,q)/dq = 0 for this stationary kernel, so with w = G^-1 kappa:
        g_V = -2 w^T dkappa/dq = 2 sum_i w_i k_i^3 (q - x_i).
        """
        return self._variance_terms(_as_queries(Q), single_precision, True)[1]

    def variance_and_gradient(
        self, Q, *, single_precision: bool = False
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(variance(Q), variance_gradient(Q))``, eqs. (3) and (6), sharing
        the forward solve ``v = L^-1 kappa``: the same solves on the same
        inputs as the two calls, so the same bits where the queries fit one
        chunk (always for a single point)."""
        return self._variance_terms(_as_queries(Q), single_precision, True)

    def _variance_terms(self, q: np.ndarray, single: bool, want_gradient: bool):
        """Variance (m,) and, if asked, its gradient (m, 3) (else None)."""
        m = q.shape[0]
        var = np.full(m, 1.0 / self._l)
        grad = np.zeros((m, 3)) if want_gradient else None
        if self._n == 0:
            return var, grad
        rel = self._rel(q)
        n = self._n
        P = self._buf.aug[:n, :3]
        if single and m == 1:
            # One point: two packed float32 solves, no square factor needed.
            K = self._kappa(rel)
            packed = self._buf.packed32
            v = stpsv(n, packed, K[0].astype(np.float32), lower=0, trans=1)
            v64 = v.astype(np.float64)  # sums of squares in float64
            var[0] -= float(v64 @ v64)
            if want_gradient:
                w = stpsv(n, packed, v, lower=0, trans=0)  # L^T w = v
                K *= K * K
                M = w.astype(np.float64) * K[0]
                grad[0] = 2.0 * (rel[0] * M.sum() - M @ P)
            return np.maximum(var, 0.0, out=var), grad
        L = self._square_factor(single)
        dtype = L.dtype
        for s, e in self._chunks(m, per_point=3 if want_gradient else 1):
            K = self._kappa(rel[s:e])
            Kt = K.T.astype(dtype) if single else K.T
            if not want_gradient:
                V = solve_triangular(
                    L, Kt, lower=True, check_finite=False, overwrite_b=True
                )
                var[s:e] -= _column_sums_of_squares(V)
                continue
            V = solve_triangular(L, Kt, lower=True, check_finite=False)
            var[s:e] -= _column_sums_of_squares(V)
            W = solve_triangular(
                L, V, lower=True, trans="T", check_finite=False, overwrite_b=True
            )  # (n, c) = G^-1 kappa
            K *= K * K
            M = W.T * K  # w_i k_i^3, (c, n)
            grad[s:e] = 2.0 * (rel[s:e] * M.sum(axis=1)[:, None] - M @ P)
        return np.maximum(var, 0.0, out=var), grad

    def mean_gradient(self, Q) -> np.ndarray:
        """Gradient g_F of the mean, eq. (4). Q (m, 3) -> (m, 3).

        Uses dk/dq = -(q - x_i) k^3, so g = sum_i b_i k_i^3 (x_i - q).
        """
        q = _as_queries(Q)
        out = np.zeros((q.shape[0], 3))
        if self._n == 0:
            return out
        rel = self._rel(q)
        n = self._n
        rhs = np.empty((n, 4))
        rhs[:, 0] = self._b
        rhs[:, 1:] = self._b[:, None] * self._buf.aug[:n, :3]
        for s, e in self._chunks(q.shape[0]):
            K = self._kappa(rel[s:e])
            K *= K * K
            t = K @ rhs
            out[s:e] = t[:, 1:] - rel[s:e] * t[:, :1]
        return out

    def normal(self, Q) -> np.ndarray:
        """Unit normal n_F = g_F / |g_F|, eq. (5). Q (m, 3) -> (m, 3).

        Rows are zero where |g_F| is below 1e-12 times the bound
        sum_i |b_i| / l^2 on |g_F| (numerically zero gradient).
        """
        g = self.mean_gradient(Q)
        norm = np.linalg.norm(g, axis=1)
        tol = 1e-12 * float(np.abs(self._b).sum()) / self._l2
        ok = norm > tol
        out = np.zeros_like(g)
        out[ok] = g[ok] / norm[ok, None]
        return out

    def mean_hessian(self, Q) -> np.ndarray:
        """Hessian of the mean. Q (m, 3) -> (m, 3, 3).

        d2k/dq dq^T = 3 k^5 r r^T - k^3 I with r = q - x_i, so
        H = sum_i b_i (3 k_i^5 r_i r_i^T - k_i^3 I).
        """
        q = _as_queries(Q)
        m = q.shape[0]
        out = np.zeros((m, 3, 3))
        if self._n == 0:
            return out
        rel = self._rel(q)
        n = self._n
        P = self._buf.aug[:n, :3]
        # Moments of the data: [1, p, p p^T (6 unique)] weighted later by b k^5.
        iu = np.triu_indices(3)
        rhs = np.empty((n, 10))
        rhs[:, 0] = 1.0
        rhs[:, 1:4] = P
        rhs[:, 4:] = (P[:, :, None] * P[:, None, :])[:, iu[0], iu[1]]
        rhs *= self._b[:, None]
        eye = np.eye(3)
        for s, e in self._chunks(m):
            K = self._kappa(rel[s:e])
            K3 = K * K * K
            K5 = K3 * K * K
            t5 = K5 @ rhs  # (c, 10)
            s0 = t5[:, 0]
            s1 = t5[:, 1:4]
            s2 = np.empty((e - s, 3, 3))
            s2[:, iu[0], iu[1]] = t5[:, 4:]
            s2[:, iu[1], iu[0]] = t5[:, 4:]
            x = rel[s:e]
            # sum_i w_i (x - p_i)(x - p_i)^T with w_i = b_i k_i^5
            rr = (
                s0[:, None, None] * (x[:, :, None] * x[:, None, :])
                - x[:, :, None] * s1[:, None, :]
                - s1[:, :, None] * x[:, None, :]
                + s2
            )
            out[s:e] = 3.0 * rr - (K3 @ self._b)[:, None, None] * eye
        return out


def log_marginal_likelihood(
    points, values, *, length_scale: float, noise_std: float, prior_mean: float
) -> float:
    """log p(Y | X) of the GP of eqs. (2)-(7) at length scale l on these data
    (:meth:`GPImplicitSurface.log_marginal_likelihood` of the model built
    from them): one Cholesky factorisation, O(n^3), about 0.3 s at n = 3000.
    """
    model = GPImplicitSurface(length_scale, noise_std, prior_mean)
    model.add(points, values)
    return model.log_marginal_likelihood()


def fit_length_scale(
    points, values, candidates, *, noise_std: float, prior_mean: float
) -> tuple[float, list[float]]:
    """The length scale among ``candidates`` the data make most likely
    (type-II maximum likelihood over a grid; the first of equal ones), and
    each candidate's :func:`log_marginal_likelihood`."""
    candidates = [float(c) for c in candidates]
    if not candidates:
        raise ValueError("fit_length_scale needs at least one candidate")
    lml = [
        log_marginal_likelihood(
            points, values, length_scale=c, noise_std=noise_std, prior_mean=prior_mean
        )
        for c in candidates
    ]
    return candidates[int(np.argmax(lml))], lml


def _column_sums_of_squares(V: np.ndarray) -> np.ndarray:
    """sum_i V_ij^2 per column, accumulated in float64 whatever V's dtype."""
    if V.dtype == np.float64:
        return np.einsum("ij,ij->j", V, V)
    return np.einsum("ij,ij->j", V, V, dtype=np.float64)


def _unpack(packed: np.ndarray, n: int) -> np.ndarray:
    """Square lower factor (n, n), C order, from row-major lower packed rows
    (of the packed array's dtype)."""
    L = np.zeros((n, n), dtype=packed.dtype)
    off = 0
    for i in range(n):
        L[i, : i + 1] = packed[off : off + i + 1]
        off += i + 1
    return L
