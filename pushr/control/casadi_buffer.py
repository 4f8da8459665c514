"""A CasADi function called on numpy memory the caller owns: no conversion of the arguments per call.

CasADi's Python call converts every numpy argument to a ``DM`` and every result back; that costs about 40 us
per argument (measured on the bench machine), so the eight arguments of a warm-started ``nlpsol`` call took
0.3 ms, more than the solve itself.  ``Function.buffer()`` (CasADi's own low-overhead evaluation interface)
evaluates on bound memory instead; :class:`BufferedFunction` owns that memory as numpy arrays.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray


class BufferedFunction:
    """``function`` (dense inputs and outputs only) evaluated through its buffer.

    ``f(name=value, ...)`` copies each given value into that input's array (an input not given takes the
    function's default, e.g. zero multipliers for an ``nlpsol``), evaluates, and returns the output arrays by
    name.  The returned arrays are this object's own and are overwritten by the next call: copy what you keep.
    :meth:`stats` reports the last evaluation (e.g. an ``nlpsol``'s status); a failed evaluation raises
    ``RuntimeError``, as CasADi's own call does.
    """

    def __init__(self, function: ca.Function) -> None:
        for i in range(function.n_in()):
            if not function.sparsity_in(i).is_dense():
                raise ValueError(f"{function.name()}: input {function.name_in(i)!r} is sparse")
        for i in range(function.n_out()):
            if not function.sparsity_out(i).is_dense():
                raise ValueError(f"{function.name()}: output {function.name_out(i)!r} is sparse")
        self.function = function
        self._defaults = {name: float(function.default_in(i)) for i, name in enumerate(function.name_in())}
        self.inputs = {name: np.zeros(function.nnz_in(i)) for i, name in enumerate(function.name_in())}
        self.outputs = {name: np.zeros(function.nnz_out(i)) for i, name in enumerate(function.name_out())}
        self._bind()

    def _bind(self) -> None:
        self._buffer, self._evaluate = self.function.buffer()
        for i, array in enumerate(self.inputs.values()):
            self._buffer.set_arg(i, memoryview(array))  # type: ignore[call-arg, arg-type]  # the size is the buffer's
        for i, array in enumerate(self.outputs.values()):
            self._buffer.set_res(i, memoryview(array))  # type: ignore[call-arg, arg-type]  # the size is the buffer's

    def __call__(self, **values: ArrayLike) -> dict[str, NDArray[np.float64]]:
        unknown = values.keys() - self.inputs.keys()
        if unknown:
            raise TypeError(f"{self.function.name()}: no input named {', '.join(sorted(unknown))}")
        for name, array in self.inputs.items():
            value = values.get(name)
            if value is None:
                array.fill(self._defaults[name])
            else:
                np.copyto(array, np.ravel(value))  # a value of the wrong size raises here, not in CasADi
        self._evaluate()
        flag = self._buffer.ret()
        if flag:  # what CasADi's own call raises as a RuntimeError (e.g. an exception inside a solver plugin)
            raise RuntimeError(f"Error in Function::call for {self.function.name()!r}: evaluation returned {flag}")
        return self.outputs

    def stats(self) -> dict[str, Any]:
        """The wrapped function's statistics of its last evaluation through this buffer."""
        return dict(self._buffer.stats())

    # The buffer is bound to this object's arrays: a copy (pickling, deepcopy) binds a new one to its own.
    def __getstate__(self) -> dict[str, Any]:
        return {k: v for k, v in self.__dict__.items() if k not in ("_buffer", "_evaluate")}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._bind()
