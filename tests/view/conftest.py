"""Fixtures of the `dirax view` tests: fit result folders written by hand and a running server."""

from __future__ import annotations

import json
import threading

import pytest

from dirax.view import ViewSession, make_server

CIRCLE = {"cx": 150.5, "cy": 110.25, "r": 50.0, "color": [0.2, 0.6, 0.9]}


def fit_folder(path, program: str, params: dict):
    """A folder laid out as `dirax fit --out` writes it (the two files `dirax view` reads)."""
    path.mkdir(parents=True, exist_ok=True)
    (path / "params.json").write_text(json.dumps(params, indent=2), encoding="utf-8")
    (path / "summary.json").write_text(json.dumps({"program": program}), encoding="utf-8")
    return path


class Running:
    """A `ViewServer` serving in a thread; `.url` is its address."""

    def __init__(self, session: ViewSession):
        self.session = session
        self.server = make_server(session, 0)
        self.url = self.server.url
        self.thread = threading.Thread(target=self.server.serve_forever, args=(0.05,), daemon=True)
        self.thread.start()

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()
        self.thread.join(5)


@pytest.fixture
def circle_folder(tmp_path):
    return fit_folder(tmp_path / "fit", "circle", CIRCLE)


@pytest.fixture
def serve():
    """serve(source, save=None) -> a `Running` server, shut down after the test."""
    running = []

    def start(source, save=None, program=None) -> Running:
        server = Running(
            ViewSession.load(str(source), program, None if save is None else str(save))
        )
        running.append(server)
        return server

    yield start
    for server in running:
        server.close()
