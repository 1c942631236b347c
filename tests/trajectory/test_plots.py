import numpy as np
import pytest

from core.errors import InvalidParameter
from core.trajectory import ALDMP, DMP
from core.trajectory.plots import aldmp_figure, dmp_figure, plot_aldmp, plot_dmp
from tests.trajectory.helpers import demo_path, demo_time

PNG = b"\x89PNG\r\n\x1a\n"


def lines(ax, gid):
    return [line for line in ax.get_lines() if line.get_gid() == gid]


@pytest.fixture(scope="module")
def dmp_case():
    t, y = demo_time(n=300)
    return DMP.fit(t, y, n_basis=15), t, y


@pytest.fixture(scope="module")
def aldmp_case():
    t, y = demo_path(n=400)
    return ALDMP.fit(t, y, n_basis=15), t, y


def test_dmp_figure_shows_the_rollout(dmp_case):
    d, t, y = dmp_case
    fig, r = dmp_figure(d, t, y)
    axes = fig.get_axes()
    assert len(axes) == 2 + 3 + 3  # positions, Cartesian; acc, vel, phase; 3 forcing panels
    repro = lines(axes[0], "reproduction")
    assert len(repro) == 3 and len(lines(axes[0], "demo")) == 3
    for j, line in enumerate(repro):
        np.testing.assert_array_equal(line.get_xdata(), r.t + t[0])
        np.testing.assert_array_equal(line.get_ydata(), r.position[0, :, j])
    for ax, field in ((axes[2], r.acceleration), (axes[3], r.velocity)):
        for j, line in enumerate(lines(ax, "reproduction")):
            np.testing.assert_array_equal(line.get_ydata(), field[0, :, j])
    np.testing.assert_array_equal(lines(axes[4], "phase")[0].get_ydata(), r.phase[0])
    for j, ax in enumerate(axes[5:]):
        comp = lines(ax, "component")
        assert len(comp) == d.basis.n
        total = np.sum([c.get_ydata() for c in comp], axis=0)
        np.testing.assert_allclose(lines(ax, "forcing")[0].get_ydata(), total)
        np.testing.assert_allclose(total, d.forcing(r.phase[0])[:, j], atol=1e-9)


def test_aldmp_figure_shows_the_rollout(aldmp_case):
    m, t, y = aldmp_case
    fig, r = aldmp_figure(m, t, y, dofs=(0, 2))
    axes = fig.get_axes()
    assert len(axes) == 2 + 2 + 2
    for j, line in enumerate(lines(axes[0], "reproduction")):
        np.testing.assert_array_equal(line.get_ydata(), r.position[0, :, j])
    np.testing.assert_allclose(lines(axes[2], "speed")[0].get_ydata(), m.sigma_dot(r.phase[0]))
    assert len(lines(axes[2], "component")) == m.speed_basis.n
    np.testing.assert_array_equal(lines(axes[3], "phase")[0].get_ydata(), r.phase[0])
    for ax in axes[4:]:
        assert len(lines(ax, "component")) == m.basis.n


def test_png_files_are_written(tmp_path, dmp_case, aldmp_case):
    for fn, case, name in ((plot_dmp, dmp_case, "dmp.png"), (plot_aldmp, aldmp_case, "al.png")):
        out = fn(*case, tmp_path / name)
        assert out == tmp_path / name
        assert out.read_bytes()[:8] == PNG and out.stat().st_size > 10_000


def test_one_dof_and_bad_dofs(dmp_case):
    t, y = demo_time(n=200)
    d1 = DMP.fit(t, y[:, :1], n_basis=10)
    fig, _ = dmp_figure(d1, t, y[:, :1])
    assert len(fig.get_axes()) == 2 + 3 + 1
    d, t, y = dmp_case
    with pytest.raises(InvalidParameter, match="dofs"):
        dmp_figure(d, t, y, dofs=(5,))
    with pytest.raises(InvalidParameter, match="DOFs"):
        dmp_figure(d, t, y[:, :2])
