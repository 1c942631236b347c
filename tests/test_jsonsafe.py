import json
import math

import numpy as np

from core.jsonsafe import jsonable


def test_numpy_values_become_plain_json_and_non_finite_floats_null() -> None:
    value = {"a": np.arange(3), "b": (np.float32(1.5), np.int64(2), np.bool_(True)),
             "c": [float("nan"), np.inf, -1.0], 4: {"d": np.array([[1.0, np.nan]])}}
    out = jsonable(value)
    assert out == {"a": [0, 1, 2], "b": [1.5, 2, True], "c": [None, None, -1.0],
                   "4": {"d": [[1.0, None]]}}
    text = json.dumps(out, allow_nan=False)  # raises if a NaN slipped through
    assert "NaN" not in text and not any(
        isinstance(v, float) and not math.isfinite(v) for v in out["c"] if v is not None)
