"""Low-overhead numeric calls of CasADi Functions (the buffer API: ~0.5 us instead of ~30 us per call)."""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = ["FastFunction"]


class FastFunction:
    """Call a dense-input CasADi Function with numpy vectors; returns copies of its outputs as 1-D arrays."""

    def __init__(self, f: ca.Function):
        self.f = f
        self.out = {f.name_out(i): i for i in range(f.n_out())}  # output positions by name
        self._args = [np.zeros(f.size1_in(i) * f.size2_in(i)) for i in range(f.n_in())]
        self._res = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
        for i in range(f.n_out()):
            if f.nnz_out(i) != f.numel_out(i):
                raise ValueError(f"{f.name()}: output {i} is sparse; FastFunction needs dense outputs")
        self._buf, self._eval = f.buffer()
        for i, a in enumerate(self._args):
            self._buf.set_arg(i, memoryview(a))  # type: ignore[arg-type]  # numpy buffers
        for i, r in enumerate(self._res):
            self._buf.set_res(i, memoryview(r))  # type: ignore[arg-type]

    def __call__(self, *args) -> list[np.ndarray]:
        """Evaluate at numeric arguments; returns the outputs as arrays (reused buffers: copy to keep them)."""
        if len(args) != len(self._args):
            raise TypeError(f"{self.f.name()}: {len(args)} arguments for {len(self._args)} inputs")
        for dst, src in zip(self._args, args):  # noqa: B905 - counted above (strict=True costs 0.5 us a call)
            dst[:] = src
        self._eval()
        return [r.copy() for r in self._res]
