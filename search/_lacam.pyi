"""Types of the compiled LaCAM* kernel (``search/_lacam.pyx``)."""

import math

def moves_conflict_test(
    kinematic: int,
    ax0: float,
    ay0: float,
    ax1: float,
    ay1: float,
    bx0: float,
    by0: float,
    bx1: float,
    by1: float,
    rsum: float,
) -> bool: ...

class Search:
    calls: int
    checks: int
    iterations: int
    generated: int
    rewires: int
    best_cost: float
    best_configs: list[list[int]] | None
    exhausted: bool
    preference_calls: int
    def __init__(self, tables, priorities, anytime: bool = True, prefer=None) -> None: ...
    def run(self, max_iterations: int, deadline: float = math.inf) -> str: ...
    def offer(self, cost: float) -> None: ...
    def counters(self) -> dict: ...
