"""Plain JSON values from numpy results: arrays as lists, numpy scalars as Python ones.

Non-finite floats become ``None`` (JSON has no NaN; a chart library reads ``null`` as a gap).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

__all__ = ["jsonable"]


def jsonable(value: Any) -> Any:
    """``value`` with numpy arrays and scalars turned into JSON values, NaN and inf into None.

    Mappings keep their keys (as strings); lists and tuples become lists.
    """
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if hasattr(value, "tolist"):  # numpy arrays and scalars
        return jsonable(value.tolist())
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    return value
