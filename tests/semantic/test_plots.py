import numpy as np
from matplotlib.image import imread

from core.figures import save_png
from core.semantic import PSM, confusion_figure, cross_task_likelihoods, psm_bar_figure


def test_psm_bars_png(tmp_path):
    models = {"grasp": PSM(np.array([0, 1, 5, 9]), 10), "pour": PSM(np.array([7, 8, 9, 6]), 10)}
    fig = psm_bar_figure(models, title="milk")
    axes = fig.get_axes()
    assert len(axes) == 2
    heights = [p.get_height() for p in axes[0].patches]
    np.testing.assert_allclose(heights, models["grasp"].p_event)
    path = save_png(fig, tmp_path / "psm.png", dpi=50)
    image = imread(path)
    w, h = fig.get_size_inches() * 50
    assert image.shape[:2] == (round(h), round(w))


def test_confusion_png(tmp_path):
    rng = np.random.default_rng(0)
    examples = {a: [(rng.random(30) < 0.2).astype(np.uint8) for _ in range(5)] for a in "abc"}
    result = cross_task_likelihoods(examples, n_states=5)
    fig = confusion_figure(result, title="Fig. 16")
    np.testing.assert_array_equal(fig.get_axes()[0].get_images()[0].get_array(), result.matrix)
    path = save_png(fig, tmp_path / "confusion.png", dpi=40)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
