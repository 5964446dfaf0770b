"""Acquisition functions for tactile shape exploration.

An acquisition function a(x): R^3 -> R encodes where it is interesting to
explore (paper section IV). The strategies (``strategies.py``) need its value
and its gradient on the current GP implicit surface model:

- :class:`VarianceAcquisition`, a(x) = V_F(x), eq. (9);
- :class:`NormalFindingAcquisition`, a(x) = <n_d, n_F(x)> / |n_d|, eq. (30);
- :class:`RangeRestriction`, a~(x) = a(x) + P(x), eqs. (31)-(32), which wraps
  any other acquisition with the height potential of eq. (32).

All methods take points ``X`` as ``(m, 3)`` or a single ``(3,)`` point and
return ``(m,)`` values and ``(m, 3)`` gradients (``m = 1`` for a single
point). The GP model only needs the methods of ``gpis.GPImplicitSurface``
used here (``variance``, ``variance_gradient``, ``mean_gradient``,
``mean_hessian``). No pydrake import.
"""

from __future__ import annotations

import abc

import numpy as np

__all__ = [
    "Acquisition",
    "NormalFindingAcquisition",
    "RangeRestriction",
    "VarianceAcquisition",
    "as_points",
    "make_acquisition",
    "range_potential",
    "range_potential_gradient",
]


def as_points(X) -> np.ndarray:
    """Returns ``X`` as a float ``(m, 3)`` array (a ``(3,)`` point gives m = 1)."""
    P = np.asarray(X, dtype=float)
    if P.ndim == 1:
        P = P.reshape(1, -1)
    if P.ndim != 2 or P.shape[1] != 3:
        raise ValueError(f"expected points of shape (m, 3) or (3,), got {P.shape}")
    return P


class Acquisition(abc.ABC):
    """An acquisition function a(x) on a GP implicit surface model (section IV).

    Subclasses implement :meth:`value` ``(m,)`` and :meth:`gradient`
    ``(m, 3)``; both accept ``(m, 3)`` or ``(3,)`` points.
    """

    @abc.abstractmethod
    def value(self, gp, X) -> np.ndarray:
        """a(x) at the points ``X`` ``(m, 3)``; returns ``(m,)``."""

    @abc.abstractmethod
    def gradient(self, gp, X) -> np.ndarray:
        """The gradient of a(x) at the points ``X`` ``(m, 3)``; returns ``(m, 3)``."""

    def value_and_gradient(self, gp, X) -> tuple[np.ndarray, np.ndarray]:
        """``(value(gp, X), gradient(gp, X))``; subclasses may share work."""
        return self.value(gp, X), self.gradient(gp, X)


class VarianceAcquisition(Acquisition):
    """a(x) = V_F(x), the GP variance, eq. (9); its gradient is eq. (6).

    Args:
        single_precision: evaluate both with the GP's float32 factor
            (``GPImplicitSurface.variance(..., single_precision=True)``):
            about half the cost past a few thousand points, ~1e-5 absolute
            error (docs/decisions.md). The default is the float64 solve.
    """

    def __init__(self, *, single_precision: bool = False):
        self.single_precision = bool(single_precision)

    def _precision(self) -> dict:
        # A duck-typed model without the option keeps working in float64.
        return {"single_precision": True} if self.single_precision else {}

    def value(self, gp, X) -> np.ndarray:
        v = gp.variance(as_points(X), **self._precision())
        return np.asarray(v, dtype=float).reshape(-1)

    def gradient(self, gp, X) -> np.ndarray:
        g = gp.variance_gradient(as_points(X), **self._precision())
        return np.asarray(g, dtype=float).reshape(-1, 3)

    def value_and_gradient(self, gp, X) -> tuple[np.ndarray, np.ndarray]:
        both = getattr(gp, "variance_and_gradient", None)
        if both is None:
            return super().value_and_gradient(gp, X)
        v, g = both(as_points(X), **self._precision())  # one shared solve
        return (
            np.asarray(v, dtype=float).reshape(-1),
            np.asarray(g, dtype=float).reshape(-1, 3),
        )

    def __repr__(self) -> str:
        if self.single_precision:
            return "VarianceAcquisition(single_precision=True)"
        return "VarianceAcquisition()"


class NormalFindingAcquisition(Acquisition):
    """Normal finding, eq. (30): a(x) = <n_d, n_F(x)> / |n_d| in [-1, 1].

    n_F = g / |g| with g the GP mean gradient, eqs. (4)-(5). Its gradient uses
    the mean Hessian H: d n_F / dx = (I - n n^T) H / |g|, hence

        grad a = H (I - n n^T) n_d / (|g| |n_d|).

    Where the mean gradient vanishes (|g| = 0) the normal is undefined; value
    and gradient are 0 there.

    Args:
        desired_normal: (3,) the desired surface normal n_d; any nonzero
            finite length (only its direction matters).
    """

    def __init__(self, desired_normal):
        n_d = np.asarray(desired_normal, dtype=float).reshape(-1)
        if n_d.shape != (3,):
            raise ValueError(f"desired_normal must have 3 entries, got {n_d.shape}")
        if not np.all(np.isfinite(n_d)):
            raise ValueError(f"desired_normal must be finite, got {n_d}")
        norm = float(np.linalg.norm(n_d))
        if norm <= 1e-12:
            raise ValueError("desired_normal must be nonzero")
        self._n_d = n_d
        self._unit = n_d / norm

    @property
    def desired_normal(self) -> np.ndarray:
        """(3,) n_d as given."""
        return self._n_d.copy()

    @property
    def unit_desired_normal(self) -> np.ndarray:
        """(3,) n_d / |n_d|."""
        return self._unit.copy()

    def _normals(self, gp, P):
        g = np.asarray(gp.mean_gradient(P), dtype=float).reshape(-1, 3)
        gnorm = np.linalg.norm(g, axis=1)
        ok = gnorm > 0.0
        n = np.zeros_like(g)
        n[ok] = g[ok] / gnorm[ok, None]
        return n, gnorm, ok

    def value(self, gp, X) -> np.ndarray:
        n, _, _ = self._normals(gp, as_points(X))
        return n @ self._unit

    def gradient(self, gp, X) -> np.ndarray:
        return self.value_and_gradient(gp, X)[1]

    def value_and_gradient(self, gp, X) -> tuple[np.ndarray, np.ndarray]:
        P = as_points(X)
        n, gnorm, ok = self._normals(gp, P)
        value = n @ self._unit
        grad = np.zeros_like(P)
        if np.any(ok):
            H = np.asarray(gp.mean_hessian(P[ok]), dtype=float).reshape(-1, 3, 3)
            # (I - n n^T) n_d / |n_d| = u - n <n, u>, the tangential part of u.
            tangential = self._unit[None, :] - n[ok] * value[ok, None]
            grad[ok] = np.einsum("mij,mj->mi", H, tangential) / gnorm[ok, None]
        return value, grad

    @staticmethod
    def converged(value, threshold: float = 0.95):
        """Whether a normal-finding value counts as found (a >= threshold).

        The paper's target is a(x*) = 1 (section VII-B.2); a real GP normal
        never reaches it exactly, so a threshold is used. Elementwise.
        """
        result = np.asarray(value, dtype=float) >= threshold
        return bool(result) if result.ndim == 0 else result

    def __repr__(self) -> str:
        return f"NormalFindingAcquisition(desired_normal={self._n_d.tolist()})"


def range_potential(X, z_limit: float, c: float) -> np.ndarray:
    """The height potential P(x) of eq. (32); returns ``(m,)``.

    P(x) = -c (x_3 - z_limit)^2 for x_3 < z_limit, else 0. It is C^1: both P
    and its derivative vanish at x_3 = z_limit.
    """
    P = as_points(X)
    dz = np.minimum(P[:, 2] - float(z_limit), 0.0)
    return -float(c) * dz * dz


def range_potential_gradient(X, z_limit: float, c: float) -> np.ndarray:
    """The gradient of the potential (32); returns ``(m, 3)``.

    dP/dx_3 = -2 c (x_3 - z_limit) for x_3 < z_limit (pointing up, back into
    the allowed range for c > 0), else 0; the x_1, x_2 parts are 0.
    """
    P = as_points(X)
    dz = np.minimum(P[:, 2] - float(z_limit), 0.0)
    grad = np.zeros_like(P)
    grad[:, 2] = -2.0 * float(c) * dz
    return grad


class RangeRestriction(Acquisition):
    """a~(x) = a(x) + P(x), eq. (31), with the height potential P of eq. (32).

    Points below ``z_limit`` become less interesting, by -c (x_3 - z_limit)^2;
    above it the base acquisition is unchanged. The paper's PR2 run used
    ``z_limit = 0.56`` and ``c = 100``.

    Args:
        base: the wrapped :class:`Acquisition`.
        z_limit: the height below which exploration is penalised [m].
        c: the penalty weight (>= 0) [1/m^2 in units of a].
    """

    def __init__(self, base: Acquisition, z_limit: float, c: float):
        if not isinstance(base, Acquisition):
            raise TypeError(f"base must be an Acquisition, got {type(base).__name__}")
        z_limit = float(z_limit)
        c = float(c)
        if not np.isfinite(z_limit):
            raise ValueError(f"z_limit must be finite, got {z_limit}")
        if not np.isfinite(c) or c < 0.0:
            raise ValueError(f"c must be finite and >= 0, got {c}")
        self.base = base
        self.z_limit = z_limit
        self.c = c

    def potential(self, X) -> np.ndarray:
        """P(x) of eq. (32), ``(m,)``."""
        return range_potential(X, self.z_limit, self.c)

    def potential_gradient(self, X) -> np.ndarray:
        """The gradient of P, ``(m, 3)``."""
        return range_potential_gradient(X, self.z_limit, self.c)

    def value(self, gp, X) -> np.ndarray:
        P = as_points(X)
        return self.base.value(gp, P) + self.potential(P)

    def gradient(self, gp, X) -> np.ndarray:
        P = as_points(X)
        return self.base.gradient(gp, P) + self.potential_gradient(P)

    def value_and_gradient(self, gp, X) -> tuple[np.ndarray, np.ndarray]:
        P = as_points(X)
        value, grad = self.base.value_and_gradient(gp, P)
        return value + self.potential(P), grad + self.potential_gradient(P)

    def __repr__(self) -> str:
        return f"RangeRestriction({self.base!r}, z_limit={self.z_limit}, c={self.c})"


_KINDS = {
    "variance": "variance",
    "normal_finding": "normal_finding",
    "normal-finding": "normal_finding",
    "normal": "normal_finding",
}


def make_acquisition(kind: str, **params) -> Acquisition:
    """Builds an acquisition function by name.

    Args:
        kind: ``"variance"`` (eq. 9) or ``"normal_finding"`` (eq. 30; also
            spelled ``"normal-finding"``).
        **params: ``desired_normal`` (required for normal finding);
            ``single_precision`` (variance only, see
            :class:`VarianceAcquisition`);
            ``z_limit`` and ``c`` (default 100) wrap the result in a
            :class:`RangeRestriction`, eqs. (31)-(32); a ``z_limit`` of None
            means no restriction.

    Raises:
        ValueError: on an unknown kind, a missing ``desired_normal`` or an
            unexpected parameter.
    """
    key = _KINDS.get(str(kind).strip().lower())
    if key is None:
        raise ValueError(
            f"unknown acquisition kind {kind!r}; expected one of "
            "'variance', 'normal_finding'"
        )
    params = dict(params)
    z_limit = params.pop("z_limit", None)
    c = params.pop("c", 100.0)
    if key == "variance":
        single = bool(params.pop("single_precision", False))
        base: Acquisition = VarianceAcquisition(single_precision=single)
    else:
        if "desired_normal" not in params:
            raise ValueError("normal_finding acquisition needs desired_normal")
        base = NormalFindingAcquisition(params.pop("desired_normal"))
    if params:
        raise ValueError(
            f"unexpected parameters for {key!r} acquisition: {sorted(params)}"
        )
    if z_limit is None:
        return base
    return RangeRestriction(base, z_limit=z_limit, c=c)
