"""schemathesis over the OpenAPI schema: no generated request may give a 5xx."""

from __future__ import annotations

import pytest
import schemathesis
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings

from core.experiments.registry import EXPERIMENTS
from server.app import create_app
from tests.server.fake_experiments import COUNT


@pytest.fixture
def app_running(tmp_path, embedded, request):
    from server.config import Settings
    from tests.conftest import free_port

    s = Settings(port=free_port(), studio=False, data_dir=tmp_path / "data",
                 recordings_dir=embedded)
    app = create_app(s, experiments={**EXPERIMENTS, "count": COUNT})
    with TestClient(app):
        yield app


def test_no_5xx_anywhere(app_running) -> None:
    schema = schemathesis.openapi.from_asgi("/openapi.json", app_running)
    failures, calls = [], []
    operations = list(schema.get_all_operations())
    for result in operations:
        operation = result.ok()
        strategy = operation.as_strategy()

        @settings(max_examples=25, deadline=None, database=None,
                  suppress_health_check=list(HealthCheck))
        @given(case=strategy)
        def check(case) -> None:
            response = case.call()
            calls.append((case.method, case.path, response.status_code))
            if response.status_code >= 500:
                failures.append((case.method, case.formatted_path, response.status_code,
                                 response.text[:200]))

        check()
    assert failures == []
    assert {(m, p) for m, p, _ in calls} == {(o.ok().method.upper(), o.ok().path)
                                            for o in operations}
    assert len(calls) > 5 * len(operations)
