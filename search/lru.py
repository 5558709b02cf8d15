"""A bounded least-recently-used cache, shared by the constraint tree's caches (MDDs, split children)."""

from __future__ import annotations

import collections
from collections.abc import Callable, Hashable
from typing import Generic, TypeVar

V = TypeVar("V")


class LRU(Generic[V]):
    """At most ``size`` values; ``get(key, build)`` returns the cached value or builds, keeps and
    returns it, dropping the least recently used entry when full. Counts ``hits`` and ``misses``."""

    def __init__(self, size: int):
        if size < 1:
            raise ValueError(f"LRU size must be at least 1, got {size}")
        self.size = size
        self.hits = 0
        self.misses = 0
        self._d: collections.OrderedDict[Hashable, V] = collections.OrderedDict()

    def get(self, key: Hashable, build: Callable[[], V]) -> V:
        d = self._d
        if key in d:
            self.hits += 1
            d.move_to_end(key)
            return d[key]
        self.misses += 1
        value = d[key] = build()
        if len(d) > self.size:
            d.popitem(last=False)
        return value

    def __len__(self) -> int:
        return len(self._d)

    def __contains__(self, key: Hashable) -> bool:
        return key in self._d
