from __future__ import annotations

import pytest

from core.errors import InvalidParameter
from server.config import Settings, is_loopback


@pytest.mark.parametrize("host", ["127.0.0.1", "127.3.4.5", "::1", "localhost"])
def test_loopback_hosts(host: str) -> None:
    assert is_loopback(host)


@pytest.mark.parametrize("host", ["0.0.0.0", "10.0.0.2", "example.org", "::"])
def test_other_hosts_are_not_loopback(host: str) -> None:
    assert not is_loopback(host)


def test_default_binds_loopback() -> None:
    s = Settings()
    assert s.host == "127.0.0.1" and s.studio_bind == "127.0.0.1"


def test_public_host_without_token_is_refused() -> None:
    with pytest.raises(InvalidParameter, match="APPRENTICE_TOKEN"):
        Settings(host="0.0.0.0")
    assert Settings(host="0.0.0.0", token="secret").studio_bind == "127.0.0.1"  # proxied


@pytest.mark.parametrize(("field", "value"), [("port", 70000), ("executor", "dask"),
                                              ("max_concurrent_runs", 0)])
def test_bad_values_name_the_field(field: str, value: object) -> None:
    with pytest.raises(InvalidParameter, match=field):
        Settings(**{field: value})


def test_environment_variables(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("APPRENTICE_PORT", "9123")
    monkeypatch.setenv("APPRENTICE_STUDIO", "false")
    s = Settings.from_env(studio_port=9124)
    assert (s.port, s.studio, s.studio_port) == (9123, False, 9124)
    monkeypatch.setenv("APPRENTICE_PORT", "eighty")
    with pytest.raises(InvalidParameter, match="eighty"):
        Settings.from_env()
