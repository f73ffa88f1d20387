"""Reading one TOML table of a problem file: typed keys, and errors that name the key and the file.

Shared by every section reader of :mod:`rss_plan.problem`, the ``[path]`` reader included.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..errors import ProblemFileError

__all__ = ["TableReader"]


class TableReader:
    """A TOML table being read: tracks which keys were used."""

    def __init__(self, data: object, name: str, source: str, item: str = "") -> None:
        self.name = name
        self.source = source
        self.item = item
        if not isinstance(data, Mapping):
            raise self.section_error(f"must be a table, got {type(data).__name__}")
        self.data = dict(data)
        self.used: set[str] = set()

    def where(self, key: str) -> str:
        """``file: [section] key``, with the item (``leg 2``) of an array of tables."""
        return f"{self.source}: [{self.name}] {self.item + ', ' if self.item else ''}{key}"

    def error(self, key: str, message: str) -> ProblemFileError:
        return ProblemFileError(f"{self.where(key)}: {message}")

    def section_error(self, message: str) -> ProblemFileError:
        """An error about the table as a whole (``message`` names the keys)."""
        return ProblemFileError(f"{self.source}: [{self.name}] {self.item + ': ' if self.item else ''}{message}")

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default: object = None) -> Any:
        self.used.add(key)
        return self.data.get(key, default)

    def number(self, key: str, default: float | None = None, *, positive: bool = False, nonnegative: bool = False,
               allow_inf: bool = False) -> float:
        value = self.raw(key, default)
        if value is None:
            raise self.error(key, "is required")
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(key, f"must be a number, got {value!r}")
        value = float(value)
        if math.isnan(value) or (math.isinf(value) and not allow_inf):
            raise self.error(key, f"must be finite, got {value}")
        if positive and not value > 0:
            raise self.error(key, f"must be positive, got {value}")
        if nonnegative and not value >= 0:
            raise self.error(key, f"must be >= 0, got {value}")
        return value

    def numbers(self, key: str, length: int | tuple[int, ...], default: list | None = None) -> np.ndarray:
        value = self.raw(key, default)
        lengths = (length,) if isinstance(length, int) else length
        if value is None:
            raise self.error(key, "is required")
        if isinstance(value, (int, float)) and not isinstance(value, bool) and 1 in lengths:
            value = [value]
        if not isinstance(value, (list, tuple)) or len(value) not in lengths:
            raise self.error(key, f"must be a list of {' or '.join(map(str, lengths))} numbers, got {value!r}")
        for v in value:
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise self.error(key, f"must hold numbers only, got {v!r}")
        arr = np.array(value, dtype=float)
        if np.isnan(arr).any():
            raise self.error(key, f"must not hold NaN, got {value!r}")
        return arr

    def interval(self, key: str, default: list | None = None) -> tuple[float, float]:
        lo, hi = self.numbers(key, 2, default)
        if not (np.isfinite(lo) and np.isfinite(hi)):
            raise self.error(key, f"must be finite, got {[lo, hi]}")
        if lo > hi:
            raise self.error(key, f"lower {lo} > upper {hi}")
        return float(lo), float(hi)

    def boolean(self, key: str, default: bool) -> bool:
        value = self.raw(key, default)
        if not isinstance(value, bool):
            raise self.error(key, f"must be true or false, got {value!r}")
        return value

    def string(self, key: str, default: str | None = None, choices: Sequence[str] | None = None) -> str:
        value = self.raw(key, default)
        if not isinstance(value, str):
            raise self.error(key, f"must be a string, got {value!r}")
        if choices is not None and value not in choices:
            raise self.error(key, f"must be one of {list(choices)}, got {value!r}")
        return value

    def angles(self, key: str, length: int, default_deg: list | None = None) -> np.ndarray:
        """Read ``key`` [rad] or ``key_deg`` [deg]; returns radians."""
        if key in self.data and key + "_deg" in self.data:
            raise self.error(key, f"give {key} or {key}_deg, not both")
        if key + "_deg" in self.data or key not in self.data and default_deg is not None:
            return np.radians(self.numbers(key + "_deg", length, default_deg))
        return self.numbers(key, length)

    def finish(self) -> None:
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            allowed = sorted(self.used)
            raise self.error(unknown[0], f"unknown key; allowed here: {allowed}")
