import core.semantic as semantic


def test_all_names_exist():
    missing = [name for name in semantic.__all__ if not hasattr(semantic, name)]
    assert missing == []


def test_all_has_no_duplicates():
    assert len(semantic.__all__) == len(set(semantic.__all__))
