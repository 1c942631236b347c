"""Basis counts checked before anything is allocated; no cache of large bases."""

from __future__ import annotations

import numpy as np
import pytest

from core.errors import InvalidData, InvalidParameter
from core.trajectory import ALDMP, DMP
from core.trajectory import basis as basis_module
from core.trajectory.basis import MAX_BASIS, GaussianBasis, check_basis_count


@pytest.mark.parametrize("n", [0, -3, 10**9, MAX_BASIS + 1, 2.5, True])
def test_a_bad_count_is_refused_before_any_array(n) -> None:
    with pytest.raises(InvalidParameter, match="basis count must be an integer"):
        GaussianBasis.along_phase(n, 1.0)


def test_a_fit_checks_the_count_against_the_data_first(monkeypatch) -> None:
    def never(*args, **kwargs):
        raise AssertionError("a basis was built before the count was checked")

    monkeypatch.setattr(GaussianBasis, "along_phase", classmethod(never))
    t = np.linspace(0, 1, 50)
    y = np.stack([t, t**2], axis=1)
    for fit in (DMP.fit, ALDMP.fit):
        with pytest.raises(InvalidData, match="60 basis functions need at least 60 samples"):
            fit(t, y, n_basis=60)
        with pytest.raises(InvalidParameter, match="basis count"):
            fit(t, y, n_basis=20_000_000)


def test_large_bases_are_not_cached() -> None:
    before = basis_module._phase_basis.cache_info().currsize
    a, b = GaussianBasis.along_phase(3000, 2.0), GaussianBasis.along_phase(3000, 2.0)
    assert a is not b and np.array_equal(a.centers, b.centers)
    assert basis_module._phase_basis.cache_info().currsize == before
    assert GaussianBasis.along_phase(40, 2.0) is GaussianBasis.along_phase(40, 2.0)


def test_the_count_check_names_the_samples() -> None:
    assert check_basis_count(30, 30) == 30
    with pytest.raises(InvalidData, match="31 basis functions need at least 31 samples, got 30"):
        check_basis_count(31, 30)
