"""The request guards: JSON measured without parsing, Host and Origin names, the token kept out
of logs, MemoryError answered with a message, and a write that committed never told 503."""

from __future__ import annotations

import json
import logging
import time

import httpx
import numpy as np
import pytest

from core.errors import StoreError
from server.access import RedactToken, redact
from server.body_limits import json_extent
from server.host_check import host_name, loopback_name, same_origin
from server.services import labels, recordings
from server.store import Store
from tests.server.live_server import live_server


def _depth(value) -> int:
    if isinstance(value, dict):
        return 1 + max((_depth(v) for v in value.values()), default=0)
    if isinstance(value, list):
        return 1 + max((_depth(v) for v in value), default=0)
    return 0


def _digits(text: str) -> int:
    best = run = 0
    for c in text:
        run = run + 1 if c.isdigit() else 0
        best = max(best, run)
    return best


def _random_json(rng: np.random.Generator, depth: int):
    kind = rng.integers(0, 6) if depth < 6 else rng.integers(3, 6)
    if kind == 0:
        return [_random_json(rng, depth + 1) for _ in range(rng.integers(0, 4))]
    if kind == 1:
        return {f"k{i}": _random_json(rng, depth + 1) for i in range(rng.integers(0, 4))}
    if kind == 2:
        return [[_random_json(rng, depth + 2)]]
    if kind == 3:  # strings full of what must not count: brackets, quotes, escapes, digits
        return "".join(rng.choice(list('[]{}"\\0123456789ab\n'), size=rng.integers(0, 12)))
    if kind == 4:
        return int(rng.integers(-10**12, 10**12))
    return float(rng.normal()) * 10.0 ** int(rng.integers(-5, 5))


def test_json_extent_equals_the_parsed_depth_and_the_longest_number() -> None:
    rng = np.random.default_rng(4)
    for _ in range(300):
        value = _random_json(rng, 0)
        text = json.dumps(value)
        numbers = "".join(
            c if c.isdigit() else " " for c in json.dumps(_numbers_only(value)))
        assert json_extent(text.encode()) == (_depth(value), _digits(numbers)), text


def _numbers_only(value):
    """``value`` with its strings emptied: what the digit count may see."""
    if isinstance(value, dict):
        return [_numbers_only(v) for v in value.values()]
    if isinstance(value, list):
        return [_numbers_only(v) for v in value]
    return "" if isinstance(value, str) else value


def test_json_extent_of_a_deep_or_long_body() -> None:
    assert json_extent(b"[" * 100_000 + b"]" * 100_000) == (100_000, 0)
    assert json_extent(b'{"a": "[[[[[", "b": ' + b"7" * 5000 + b"}") == (1, 5000)
    assert json_extent(b'["\\\\", "\\"[", [1]]') == (2, 1)  # escaped quote, escaped backslash


@pytest.mark.parametrize(("header", "name"), [
    ("127.0.0.1:8000", "127.0.0.1"), ("localhost", "localhost"), ("[::1]:8000", "::1"),
    ("Evil.Example:80", "evil.example"), ("::1", "::1")])
def test_host_name_drops_the_port(header: str, name: str) -> None:
    assert host_name(header) == name


@pytest.mark.parametrize(("name", "loopback"), [
    ("localhost", True), ("app.localhost", True), ("127.8.9.1", True), ("::1", True),
    ("localhost.evil.example", False), ("evil.example", False), ("10.0.0.1", False),
    ("0.0.0.0", False), ("127.0.0.1.nip.io", False)])
def test_loopback_names(name: str, loopback: bool) -> None:
    assert loopback_name(name) is loopback


def test_same_origin_compares_the_origin_with_the_host() -> None:
    assert same_origin("http://127.0.0.1:8000", "127.0.0.1:8000")
    assert not same_origin("http://127.0.0.1:8001", "127.0.0.1:8000")
    assert not same_origin("http://evil.example", "127.0.0.1:8000")
    assert not same_origin("null", "127.0.0.1:8000")
    assert not same_origin("file://127.0.0.1:8000", "127.0.0.1:8000")


def test_the_token_is_redacted_from_log_records() -> None:
    assert redact("/a?token=abc&b=1") == "/a?token=<redacted>&b=1"
    assert redact("/a?b=1&apprentice_token=xyz") == "/a?b=1&apprentice_token=<redacted>"
    assert redact("/a?notoken=1") == "/a?notoken=1"
    record = logging.LogRecord("uvicorn.access", logging.INFO, "", 0,
                               '%s - "%s %s HTTP/%s" %d', ("1.2.3.4", "GET",
                                                          "/x?token=s3cret", "1.1", 200), None)
    assert RedactToken().filter(record) is True
    assert "s3cret" not in record.getMessage() and "token=<redacted>" in record.getMessage()


@pytest.fixture
def slow_server(settings, embedded, monkeypatch):
    """A real server whose request limit is 0.3 s, with a label write that takes 1 s."""
    real = labels.set_labels

    def slow_set_labels(ctx, recording_id, segments):
        stored = real(ctx, recording_id, segments)  # committed ...
        time.sleep(1.0)  # ... and slow to answer
        return stored

    monkeypatch.setattr(labels, "set_labels", slow_set_labels)
    from server.app import create_app

    app = create_app(settings.replace(studio=False, recordings_dir=embedded,
                                      request_timeout_s=0.3))
    with live_server(app) as base:
        yield base


def test_a_write_that_committed_is_answered_not_told_503(slow_server: str) -> None:
    url = f"{slow_server}/api/recordings/milk-00/labels"
    segments = [{"action": "pour", "start": 1, "end": 9}]
    r = httpx.put(url, json={"segments": segments}, timeout=30)
    assert r.status_code == 200, r.text  # 1 s past the 0.3 s limit, yet its own answer
    assert r.json()["segments"] == segments
    assert httpx.get(url).json()["segments"] == segments


def test_memory_error_answers_413_for_a_write_and_503_for_a_read(settings, embedded,
                                                                 monkeypatch) -> None:
    def out_of_memory(*args, **kwargs):
        raise MemoryError

    monkeypatch.setattr(recordings, "ingest_labelled", out_of_memory)
    monkeypatch.setattr(recordings, "frame_image", out_of_memory)
    from server.app import create_app

    app = create_app(settings.replace(studio=False, recordings_dir=embedded))
    with live_server(app) as base:
        up = httpx.post(f"{base}/api/recordings", files=[("files", ("e.json", b"[0,1]"))],
                        data={"task": "milk"})
        assert up.status_code == 413 and "more memory" in up.json()["detail"]
        read = httpx.get(f"{base}/api/recordings/milk-00/frames/0")
        assert read.status_code == 503 and "ran out of memory" in read.json()["detail"]
        assert read.headers["retry-after"] == "5"


def test_no_store_read_after_a_commit_so_no_503_for_a_write_that_happened(
        settings, embedded, monkeypatch) -> None:
    """Every read of the store fails once the server is up: writes still answer their own
    status (each write reads its row inside its transaction, and the routes read nothing after
    the commit), and what they wrote is there."""
    from core.experiments.registry import EXPERIMENTS
    from server.app import create_app
    from tests.server.fake_experiments import COUNT

    app = create_app(settings.replace(studio=False, recordings_dir=embedded),
                     experiments={**EXPERIMENTS, "count": COUNT})
    with live_server(app) as base:
        assert httpx.get(f"{base}/api/runs").status_code == 200
        real_query = Store._query

        def failing_query(self, sql, args=()):
            raise StoreError("store read failed: disk I/O error (injected)")

        monkeypatch.setattr(Store, "_query", failing_query)
        assert httpx.get(f"{base}/api/runs").status_code == 503  # a read may say 503
        run = httpx.post(f"{base}/api/runs", json={"experiment": "count",
                                                   "config": {"steps": 1}})
        up = httpx.post(f"{base}/api/recordings", data={"task": "milk"},
                        files=[("files", ("e.json", json.dumps([0, 1, 0, 1]).encode()))])
        monkeypatch.setattr(Store, "_query", real_query)
        assert run.status_code == 202, run.text
        assert up.status_code == 201, up.text
        assert httpx.get(f"{base}/api/runs/{run.json()['id']}").status_code == 200
        assert httpx.get(f"{base}/api/recordings/{up.json()['id']}").status_code == 200
