"""A run that reads "the embedded set" reads the server's library folder, not a copy of its own.

An empty ``recordings_dir`` used to make the kitchen run render the whole data set again into
the repository's ``recordings/``, beside (or over) the server's own build. ``POST /api/runs``
now points it at the library's embedded folder; a folder the client names is kept. Without a
build going on, the run does not wait (``data_wait_s`` 0).
"""

from __future__ import annotations

from pathlib import Path


def _config(client, body) -> dict:
    r = client.post("/api/runs", json=body)
    assert r.status_code == 202, r.text
    run_id = r.json()["id"]
    config = client.get(f"/api/runs/{run_id}").json()["config"]
    client.delete(f"/api/runs/{run_id}")
    return config


def test_an_empty_recordings_dir_is_the_librarys_folder(client, embedded: Path) -> None:
    config = _config(client, {"experiment": "kitchen", "config": {}})
    assert config["recordings_dir"] == str(embedded.resolve())
    assert config["data_wait_s"] == 0.0  # the data is there: no build to wait for
    given = _config(client, {"experiment": "kitchen",
                             "config": {"recordings_dir": str(embedded / "milk-01")}})
    assert given["recordings_dir"] == str((embedded / "milk-01").resolve())
