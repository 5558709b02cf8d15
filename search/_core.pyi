"""Types of the compiled low level (``search/_core.pyx``)."""

from collections.abc import Callable, Sequence

import numpy as np

class Graph:
    n: int
    def __init__(self, indptr, indices, positions: Sequence, reach: Sequence[float], half: Sequence[float]) -> None: ...

class Cat:
    K: int
    horizon: int
    def __init__(
        self, g: Graph, paths: Sequence, agent: int, radii: Sequence[float], model: int, dense_max: int = -1
    ) -> None: ...
    def move_conflicts(self, u: int, vs: Sequence[int], t: int) -> list[int]: ...
    def rest_conflicts(self, v: int, t: int) -> int: ...

class Table:
    feasible: bool
    clear: bool
    def __init__(self, table, n: int, goal: int, h: np.ndarray, dist_to: Callable[[int], np.ndarray]) -> None: ...

def reserved_astar(
    g: Graph, cat: Cat, h: np.ndarray, start: int, goal: int, unreachable: int, deadline: float
) -> tuple[list[int] | None, int]: ...
def lex_astar(
    g: Graph,
    tb: Table,
    cat: Cat | None,
    h: np.ndarray,
    dist: np.ndarray,
    start: int,
    goal: int,
    known_cost: int,
    below: int,
    max_expansions: int,
    unreachable: int,
) -> tuple[list[int] | None, int, bool]: ...
def sipp_segment(
    g: Graph,
    tb: Table,
    iv: Intervals,
    h: np.ndarray,
    dist: np.ndarray,
    static: int,
    start: int,
    t0: int,
    target_v: int,
    target_t: int,
    goal: int,
    cap: int,
    counter: int,
    max_expansions: int,
    unreachable: int,
) -> tuple[list[int] | None, int, int]: ...
def focal_astar(
    g: Graph,
    tb: Table,
    cat: Cat,
    h: np.ndarray,
    start: int,
    goal: int,
    w: float,
    max_expansions: int,
    unreachable: int,
) -> tuple[tuple[list[int], int, int] | None, int]: ...

class Detector:
    m: int
    def __init__(self, g: Graph, radii: Sequence[float], model: int) -> None: ...
    def row(self, paths: Sequence, k: int) -> tuple[np.ndarray, np.ndarray]: ...
    def table(self, paths: Sequence) -> tuple[np.ndarray, np.ndarray]: ...

def table_summary(earliest: np.ndarray, endpoint: np.ndarray) -> tuple[int, tuple[int, int, int, bool] | None]: ...
def mdd_singletons(
    g: Graph, tb: Table, h: np.ndarray, start: int, goal: int, cost: int, unreachable: int
) -> tuple[int, ...]: ...
def reduced_distances(g: Graph, tb: Table, goal: int, unreachable: int) -> np.ndarray: ...

class Grid:
    longest: float
    def __init__(self, g: Graph) -> None: ...

class Intervals:
    def __init__(self, iv: dict, n: int) -> None: ...
    def as_lists(self) -> list[list[tuple[int, int]] | None]: ...

def moves_conflicting(g: Graph, grid: Grid, u: int, v: int, rsum: float, model: int) -> list[tuple[int, int]]: ...
def moves_near(g: Graph, grid: Grid, v: int, rsum: float) -> list[tuple[int, int]]: ...
def intervals_of(tb: Table) -> Intervals: ...
def tail_of(g: Graph, tb: Table, d: np.ndarray, v: int) -> list[int]: ...
def hop_distances(g: Graph, goal: int, unreachable: int) -> np.ndarray: ...
