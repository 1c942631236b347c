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


def dense_normal_equations(b, x, y, q=None):
    f = b.features(x)
    fq = f if q is None else f * q[:, None]
    return fq.T @ f, fq.T @ y


@pytest.mark.parametrize("n, spacing, t", [(50, "time", 1000), (30, "phase", 777),
                                           (300, "time", 1500), (8, "time", 200)])
def test_banded_normal_equations_equal_dense(n, spacing, t):
    b = GaussianBasis.along_phase(n, 4.6, spacing)
    rng = np.random.default_rng(n)
    x = np.exp(-4.6 * np.sort(rng.uniform(0, 1, t)))
    y, q = rng.normal(size=(t, 3)), rng.uniform(0, 2, t)
    gram, rhs = b.normal_equations(x, y, q)
    ref_gram, ref_rhs = dense_normal_equations(b, x, y, q)
    # dropped activations are < 1e-12 of each row's largest: relative change <= (N - 1) 1e-12
    bound = (n - 1) * 1e-12 + 1e-13
    assert np.abs(gram - ref_gram).max() <= bound * np.abs(ref_gram).max()
    assert np.abs(rhs - ref_rhs).max() <= bound * np.abs(ref_rhs).max() * np.sqrt(t)


def test_normal_equations_do_not_depend_on_sample_order():
    b = GaussianBasis.along_phase(40, 4.6)
    x = np.exp(-4.6 * np.linspace(0, 1, 900))
    y = np.random.default_rng(0).normal(size=(900, 2))
    g1, r1 = b.normal_equations(x, y)
    g2, r2 = b.normal_equations(x[::-1], y[::-1])
    np.testing.assert_allclose(g1, g2, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(r1, r2, rtol=1e-12, atol=1e-13)


def test_unsorted_phases_use_the_dense_features():
    b = GaussianBasis.along_phase(40, 4.6)
    rng = np.random.default_rng(1)
    x, y = rng.uniform(0.01, 1, 500), rng.normal(size=(500, 2))
    gram, rhs = b.normal_equations(x, y)
    ref_gram, ref_rhs = dense_normal_equations(b, x, y)
    # the same dense sums up to the summation order (round-off)
    np.testing.assert_allclose(gram, ref_gram, rtol=1e-12, atol=1e-14 * np.abs(ref_gram).max())
    np.testing.assert_allclose(rhs, ref_rhs, rtol=1e-12, atol=1e-14 * np.abs(ref_rhs).max())


def test_cutoff_outside_unit_interval_is_rejected():
    b = GaussianBasis.along_phase(5, 2.0)
    with pytest.raises(InvalidParameter, match="cutoff"):
        b.normal_equations(np.linspace(1, 0.1, 10), np.zeros((10, 1)), cutoff=0.0)
