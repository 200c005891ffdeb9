"""Rollout columns: the layout every law, the plant and the loop share.

A run of ``B`` rollouts keeps its state as columns: ``q`` is ``(nq, B)``, ``v`` and every
command ``(nv, B)``; a single run is ``B = 1``. Gains broadcast as ``(n, 1)`` columns, a
reference sample is ``(m, 1)``. NumPy costs the same on ``(n, 1)`` as on ``(n,)``, so one
code path serves a single run and a batch.

:class:`ModelColumns` evaluates Pinocchio's dynamics column by column, each column with
its own model: columns whose models are the same object or equal are evaluated together
through Pinocchio's ``ModelPool`` (``rneaInParallel`` / ``abaInParallel``, on one thread
unless asked for more), a lone column by the direct call. Arms whose ``aba`` Pinocchio cannot evaluate (mimic joints)
get ``M(q)^-1 (tau - h)`` with a Cholesky solve instead.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray
from scipy.linalg.lapack import dposv

from smcpin.errors import GainError, InputError, ShapeError

FloatArray = NDArray[np.float64]
Dynamics = Callable[[FloatArray, FloatArray, FloatArray], FloatArray]


def column(name: str, value: ArrayLike, n: int) -> FloatArray:
    """A scalar or per-channel vector as an ``(n, 1)`` column (a gain that broadcasts
    over the rollouts); a value that is not finite is refused naming the gain."""
    x = np.asarray(value, dtype=float)
    if not np.isfinite(x).all():
        raise GainError(f"gain {name} must be finite, got {x.tolist()}")
    if x.ndim == 0:
        return np.full((n, 1), float(x))
    if x.shape in ((n,), (n, 1)):
        return x.reshape(n, 1).copy()
    raise ShapeError(name, f"a scalar or ({n},)", x.shape)


def matvec(A: FloatArray, x: FloatArray) -> FloatArray:
    """``A x`` column by column: ``A`` is one ``(r, c)`` matrix shared by the rollouts or a
    stack ``(B, r, c)`` of one per rollout; ``x`` is ``(c, B)``; the result ``(r, B)``."""
    # one matrix product per column, as a single rollout's A @ x: the same bits per column
    # (one (r, c) x (c, B) product would round differently as B changes)
    if A.ndim == 2:
        return A @ x if x.shape[1] == 1 else (A @ x.T[:, :, None])[:, :, 0].T  # type: ignore[no-any-return]
    if x.shape[1] == 1:  # one column for every rollout's matrix
        return (A @ x[None, :, :])[:, :, 0].T  # type: ignore[no-any-return]
    return (A @ x.T[:, :, None])[:, :, 0].T  # type: ignore[no-any-return]


def dot(a: FloatArray, b: FloatArray) -> FloatArray | float:
    """The dot product of each column of ``a`` and ``b`` (both ``(n, B)``): ``(B,)``, or a
    float for one rollout (it broadcasts the same, and costs less); to the bit what a single
    rollout's ``a[:, 0] @ b[:, 0]`` gives (contiguous rows for BLAS)."""
    if a.shape[1] == 1:
        return float(np.vdot(a, b))
    return np.vecdot(np.ascontiguousarray(a.T), np.ascontiguousarray(b.T))  # type: ignore[no-any-return]


def norm(a: FloatArray) -> FloatArray | float:
    """The Euclidean norm of each column of ``a`` ``(n, B)``: ``(B,)``, or a float for one
    rollout; correctly rounded, as ``math.sqrt(a[:, 0] @ a[:, 0])``."""
    squares = dot(a, a)
    return math.sqrt(squares) if isinstance(squares, float) else np.sqrt(squares)


def per_rollout(values: Sequence[ArrayLike]) -> FloatArray:
    """Per-channel values of every rollout (``values[b]`` for rollout ``b``) as one ``(k, 1)``
    column when they all agree, else ``(k, B)``."""
    first = np.asarray(values[0], dtype=float).reshape(-1)
    if all(np.array_equal(np.asarray(x, dtype=float).reshape(-1), first) for x in values[1:]):
        return first.reshape(-1, 1).copy()
    return np.stack([np.asarray(x, dtype=float).reshape(-1) for x in values], axis=1)


def broadcast(**lists: list[Any]) -> list[list[Any]]:
    """Lists of per-rollout values, each of length one (the same for every rollout) or ``B``,
    all made ``B`` long; e.g. ``broadcast(models=[m], options=[o1, o2])``."""
    B = max(len(values) for values in lists.values())
    if any(len(values) not in (1, B) for values in lists.values()):
        counts = " and ".join(f"{len(values)} {name.replace('_', ' ')}" for name, values in lists.items())
        raise InputError(f"{counts}: give one of each, or one per rollout")
    return [list(values) * (B if len(values) == 1 else 1) for values in lists.values()]


def symmetric(M: FloatArray) -> FloatArray:
    """The symmetric matrix whose upper triangle is that of ``M`` (what Pinocchio's
    ``crba`` fills): a copy with the strict lower triangle written from the upper one, by
    indices made once per size (``np.triu`` builds its mask anew each call, 4x the cost)."""
    out = np.array(M, dtype=float)
    rows, cols = _lower_triangle(out.shape[0])
    out[rows, cols] = out[cols, rows]
    return out


@functools.lru_cache(maxsize=64)
def _lower_triangle(n: int) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    return np.tril_indices(n, -1)  # type: ignore[return-value]


def check_threads(threads: Any) -> int:
    """A thread count for Pinocchio's pooled calls: a positive integer."""
    if isinstance(threads, bool) or not isinstance(threads, int | np.integer) or threads < 1:
        raise InputError(f"threads must be a positive integer (Pinocchio threads per batched call), got {threads!r}")
    return int(threads)


def has_mimic(model: pin.Model) -> bool:
    """Whether ``model`` has mimic joints (Pinocchio's ``aba`` does not handle them)."""
    return any(model.joints[j].shortname() == "JointModelMimic" for j in range(1, model.njoints))


def same_models(models: Sequence[pin.Model]) -> list[list[int]]:
    """The columns grouped by model: the same object or an equal model share a group."""
    groups: list[list[int]] = []
    unique: list[pin.Model] = []
    for b, m in enumerate(models):
        for g, u in enumerate(unique):
            if u is m or u == m:
                groups[g].append(b)
                break
        else:
            unique.append(m)
            groups.append([b])
    return groups


class ModelColumns:
    """Pinocchio's dynamics of ``B`` rollouts, each column with its own model.

    Attributes:
        models: one model per column.
        groups: the columns of each distinct model.
        shared: every column has the same model.
        threads: the threads each pooled call splits its columns over (the columns' results
            do not depend on it).
    """

    def __init__(self, models: Sequence[pin.Model], threads: int = 1) -> None:
        if not models:
            raise ValueError("no models")
        self.threads = check_threads(threads)
        self.models = list(models)
        self.B = len(self.models)
        self.nv = int(self.models[0].nv)
        self.groups = same_models(self.models)
        self.shared = len(self.groups) == 1
        self.datas = [self.models[g[0]].createData() for g in self.groups]
        data_of = {b: self.datas[g] for g, cols in enumerate(self.groups) for b in cols}
        self._pairs = [(self.models[b], data_of[b]) for b in range(self.B)]  # each column's model and data
        self.mimic = has_mimic(self.models[0])
        #: ``rnea(q, v, a)`` per column -> (nv, B)
        self.rnea: Dynamics = self._make("rnea")
        #: ``aba(q, v, tau)`` per column -> (nv, B) (Cholesky solve on arms with mimic joints)
        self.aba: Dynamics = self._solve_columns if self.mimic else self._make("aba")

    def _make(self, kind: str) -> Dynamics:
        single = pin.rnea if kind == "rnea" else pin.aba
        parallel = pin.rneaInParallel if kind == "rnea" else pin.abaInParallel
        nv, B, threads = self.nv, self.B, self.threads
        if B == 1:
            model, data = self.models[0], self.datas[0]
            return lambda q, v, x: single(model, data, q, v, x)[:, None]  # type: ignore[no-any-return]
        if nv == 1:
            # Pinocchio's pooled calls mishandle (1, B) arrays (only the first column is
            # computed, or the heap is corrupted): one direct call per column
            pairs = self._pairs

            def per_column(q: FloatArray, v: FloatArray, x: FloatArray) -> FloatArray:
                rows = [single(m, d, q[:, b], v[:, b], x[:, b]) for b, (m, d) in enumerate(pairs)]
                return np.array(rows).T

            return per_column
        calls: list[tuple[NDArray[np.intp], Any]] = []
        for g, cols in enumerate(self.groups):
            model = self.models[cols[0]]
            # the pool where columns share the model; a lone column calls Pinocchio directly
            # (cheaper; the two agree to rounding, ~1e-12, not to the last bit)
            scratch = pin.ModelPool(model, threads) if len(cols) > 1 else self.datas[g]
            calls.append((np.array(cols, dtype=np.intp), scratch))
        if self.shared:
            pool = calls[0][1]

            def pooled(q: FloatArray, v: FloatArray, x: FloatArray) -> FloatArray:
                out = np.empty((nv, B))
                parallel(threads, pool, q, v, x, out)
                return out

            return pooled

        # lone columns: one direct call each, over the columns' rows (cheaper than indexing columns)
        lone = [(int(cols[0]), self.models[int(cols[0])], scratch) for cols, scratch in calls if len(cols) == 1]
        lone_cols = np.array([b for b, _, _ in lone], dtype=np.intp)
        lone_pairs = [(model, data) for _, model, data in lone]
        pools = [(cols, scratch) for cols, scratch in calls if len(cols) > 1]

        def grouped(q: FloatArray, v: FloatArray, x: FloatArray) -> FloatArray:
            out = np.empty((nv, B))
            if lone:
                qs, vs, xs = q[:, lone_cols].T, v[:, lone_cols].T, x[:, lone_cols].T
                rows = [single(m, d, qb, vb, xb) for (m, d), qb, vb, xb in zip(lone_pairs, qs, vs, xs, strict=True)]
                out[:, lone_cols] = np.array(rows).T
            for cols, pool in pools:
                res = np.empty((nv, len(cols)))
                parallel(threads, pool, q[:, cols], v[:, cols], x[:, cols], res)
                out[:, cols] = res
            return out

        return grouped

    def _solve_columns(self, q: FloatArray, v: FloatArray, tau: FloatArray) -> FloatArray:
        """``M(q)^-1 (tau - h(q, v))`` per column with LAPACK's Cholesky solve (crba's
        binding returns the full symmetric M); NaN in a column whose M is not positive
        definite (the divergence check then reports it)."""
        out = np.empty((self.nv, self.B))
        for g, cols in enumerate(self.groups):
            model, data = self.models[cols[0]], self.datas[g]
            for b in cols:
                M = pin.crba(model, data, q[:, b])
                _, a, info = dposv(M, tau[:, b] - pin.nonLinearEffects(model, data, q[:, b], v[:, b]))
                out[:, b] = np.nan if info else a
        return out

    def mass_matrix(self, q: FloatArray) -> FloatArray:
        """``M(q)`` of each column, ``(B, nv, nv)``, symmetric (crba fills the upper triangle)."""
        return np.array(self.each(lambda m, d, qb: symmetric(pin.crba(m, d, qb)), q))

    def each(self, fn: Callable[..., Any], *columns: FloatArray) -> list[Any]:
        """``fn(model, data, *column_b)`` for every column ``b`` (one model and data each)."""
        return [fn(model, data, *(c[:, b] for c in columns)) for b, (model, data) in enumerate(self._pairs)]


def on_columns(
    fn: Callable[..., Any], nv: int, what: str = "external torque"
) -> Callable[[float, FloatArray, FloatArray], FloatArray]:
    """A function of one rollout's ``(t, q (nq,), v (nv,)) -> (nv,)`` evaluated on columns
    ``(nq, B)``, ``(nv, B)`` -> ``(nv, B)``; a function with the attribute ``columns = True``
    takes the columns itself (and may return ``(nv, 1)`` or ``(nv,)`` for all of them).
    Either gets its own copies of ``q`` and ``v``."""
    # the function gets copies: the plant hands out rows of its stage table, which later
    # stages overwrite (a function may keep what it is given, or write into it)
    if getattr(fn, "columns", False):

        def as_columns(t: float, q: FloatArray, v: FloatArray) -> FloatArray:
            out = np.asarray(fn(t, q.copy(), v.copy()), dtype=float)
            return out[:, None] if out.ndim == 1 else out

        as_columns.columns = True  # type: ignore[attr-defined]
        return as_columns

    def per_column(t: float, q: FloatArray, v: FloatArray) -> FloatArray:
        out = np.empty((nv, q.shape[1]))
        for b in range(q.shape[1]):
            value = np.asarray(fn(t, q[:, b].copy(), v[:, b].copy()), dtype=float)
            if value.shape not in ((nv,), (1,), ()):
                raise ShapeError(what, f"({nv},), one per joint, or a scalar", value.shape)
            out[:, b] = value
        return out

    per_column.columns = True  # type: ignore[attr-defined]
    return per_column


def integrator(model: pin.Model, B: int) -> Callable[[FloatArray, FloatArray], FloatArray]:
    """``q (+) dq`` per column: plain addition where the configuration is a vector
    (``nq == nv``, what ``pin.integrate`` computes there), ``pin.integrate`` per column
    otherwise (continuous joints, quaternions)."""
    if model.nq == model.nv:
        return lambda q, dq: q + dq  # type: ignore[no-any-return]
    nq = int(model.nq)
    integrate = pin.integrate
    if B == 1:
        return lambda q, dq: integrate(model, q, dq)[:, None]  # type: ignore[no-any-return]

    def integrate_columns(q: FloatArray, dq: FloatArray) -> FloatArray:
        out = np.empty((nq, q.shape[1]))
        for b in range(q.shape[1]):
            out[:, b] = integrate(model, q[:, b], dq[:, b])
        return out

    return integrate_columns
