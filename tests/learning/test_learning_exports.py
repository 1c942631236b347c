import core.learning


def test_every_name_in_learning_all_exists():
    missing = [n for n in core.learning.__all__ if not hasattr(core.learning, n)]
    assert missing == []
    assert len(set(core.learning.__all__)) == len(core.learning.__all__)
