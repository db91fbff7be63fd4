"""Steps computed one a call: the ``advance`` of the loop of seams and of the compiled qp loop."""

from __future__ import annotations

__all__ = ["PerStep"]


class PerStep:
    """:meth:`advance` over steps computed one a call (``__call__(k)``); ``k`` is the step under way
    (the one that raised, or the next)."""

    rows: int
    k: int = 0

    def __call__(self, k: int) -> None:
        raise NotImplementedError

    def advance(self, start: int, stop: int) -> None:
        """Steps start … stop − 1, one call each."""
        for k in range(start, stop):
            self.k = k
            self(k)
        self.k = stop
