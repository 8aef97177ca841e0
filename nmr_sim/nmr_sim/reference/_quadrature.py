"""Accurate cumulative integration of a smooth vectorised integrand.

``Cumulative(f, step)`` integrates f (x -> tuple of arrays) from 0 with an
8-point Gauss-Legendre rule on every interval [k h, (k+1) h] (error ~ h^16
f^(16), i.e. round-off for the smooth integrands used here) and caches the
node values; ``__call__(x)`` adds the Gauss-Legendre integral from the
nearest node below x, so results are accurate everywhere, not only at nodes,
with no interpolation. The node table grows lazily in chunks, so unbounded
references (sine) work for any t >= 0.
"""
from __future__ import annotations

import numpy as np

_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)


class Cumulative:
    def __init__(self, f, step: float, chunk: int = 1000):
        self.f, self.h, self.chunk = f, float(step), int(chunk)
        self.table = None  # (n_nodes, n_components), node k at x = k h

    def _integral(self, a, b):
        """int_a^b f for arrays a, b (element-wise), shape (len(a), n_comp)."""
        half, mid = 0.5 * (b - a), 0.5 * (b + a)
        x = mid[:, None] + half[:, None] * _GL_X[None, :]
        vals = np.stack(self.f(x.ravel()), axis=-1).reshape(x.shape + (-1,))
        return np.einsum('nkc,k->nc', vals, _GL_W) * half[:, None]

    def _extend(self, n_needed: int):
        n_have = 0 if self.table is None else self.table.shape[0]
        if n_have >= n_needed:
            return
        n_new = max(n_needed, n_have + self.chunk)
        k = np.arange(max(n_have - 1, 0), n_new - 1)
        pieces = self._integral(k * self.h, (k + 1) * self.h)
        if self.table is None:
            start = np.zeros((1, pieces.shape[1]))
            self.table = np.vstack([start, start + np.cumsum(pieces, axis=0)])
        else:
            self.table = np.vstack([self.table, self.table[-1] + np.cumsum(pieces, axis=0)])

    def __call__(self, x):
        """Tuple of arrays int_0^x f for x >= 0 (1-D array)."""
        x = np.asarray(x, dtype=float)
        k = np.floor(np.maximum(x, 0.0) / self.h).astype(int)
        self._extend(int(k.max()) + 2 if k.size else 2)
        base = self.table[k]
        part = self._integral(k * self.h, x)
        total = base + part
        return tuple(total[:, i] for i in range(total.shape[1]))
