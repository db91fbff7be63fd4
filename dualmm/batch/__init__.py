"""Many runs at once (issue 25): the batched engine, its variations and its table."""

from .blocks import simulate_blocks
from .engine import simulate_batch
from .result import BatchResult
from .variations import Variations

__all__ = ["BatchResult", "Variations", "simulate_batch", "simulate_blocks"]
