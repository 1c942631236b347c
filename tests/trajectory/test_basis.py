import numpy as np
import pytest

from core.errors import InvalidParameter
from core.trajectory import GaussianBasis


def test_thesis_rule_for_centres_and_widths():
    n, ax = 6, 3.0
    b = GaussianBasis.along_phase(n, ax)
    c = [np.exp(-ax * (i - 1) / (n - 1)) for i in range(1, n + 1)]
    h = [1.0 / (c[i + 1] - c[i]) ** 2 for i in range(n - 1)]
    np.testing.assert_allclose(b.centers, c, rtol=1e-15)
    np.testing.assert_allclose(b.widths, h + [h[-1]], rtol=1e-13)


def test_phase_spacing_is_linear_in_x():
    b = GaussianBasis.along_phase(5, 2.0, "phase")
    assert np.allclose(np.diff(b.centers), np.diff(b.centers)[0])
    assert b.centers[0] == 1.0 and np.isclose(b.centers[-1], np.exp(-2.0))


def test_normalized_rows_sum_to_one_and_match_naive():
    b = GaussianBasis.along_phase(8, 4.0)
    x = np.linspace(1e-4, 1, 50)
    p = b.normalized(x)
    np.testing.assert_allclose(p.sum(1), 1.0, rtol=1e-14)
    raw = np.array([[np.exp(-h * (xi - c) ** 2) for c, h in zip(b.centers, b.widths, strict=True)]
                    for xi in x])
    np.testing.assert_allclose(p, raw / raw.sum(1, keepdims=True), rtol=1e-12)
    np.testing.assert_allclose(b.features(x), p * x[:, None], rtol=1e-15)


def test_normalized_stays_defined_where_every_psi_underflows():
    b = GaussianBasis.along_phase(300, 4.6)
    assert b.activations(np.array([0.0])).sum() == 0.0
    p = b.normalized(np.array([0.0]))
    assert np.all(np.isfinite(p)) and np.isclose(p.sum(), 1.0)


def test_derivative_matches_finite_differences():
    b = GaussianBasis.along_phase(7, 3.0)
    x = np.linspace(0.06, 0.99, 40)
    e = 1e-6
    fd = (b.normalized(x + e) - b.normalized(x - e)) / (2 * e)
    np.testing.assert_allclose(b.normalized_derivative(x), fd, atol=1e-5 * np.abs(fd).max())


def test_single_basis_function_is_constant_one():
    b = GaussianBasis.along_phase(1, 2.0)
    np.testing.assert_array_equal(b.normalized(np.linspace(0, 1, 5)), np.ones((5, 1)))


@pytest.mark.parametrize("n", [0, -3])
def test_basis_count_below_one_is_rejected(n):
    with pytest.raises(InvalidParameter, match="basis count"):
        GaussianBasis.along_phase(n, 2.0)


def test_unknown_spacing_is_rejected():
    with pytest.raises(InvalidParameter, match="spacing"):
        GaussianBasis.along_phase(3, 2.0, "log")


def test_dict_round_trip():
    b = GaussianBasis.along_phase(5, 2.5)
    b2 = GaussianBasis.from_dict(b.to_dict())
    np.testing.assert_array_equal(b.centers, b2.centers)
    np.testing.assert_array_equal(b.widths, b2.widths)
