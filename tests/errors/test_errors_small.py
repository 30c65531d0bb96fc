"""Small bad inputs of issue 14 item 7: declarations no value satisfies, a negative --size, GLSL
written to an image name, parameter values that are not a dict, and a view server that must
neither save a truncated body nor print a traceback when a client goes away."""

from __future__ import annotations

import http.client
import json
import socket
import time

import pytest

import dirax as dx
from dirax.cli.main import main
from dirax.errors import DiraxError, ParamError
from dirax.shaders.circle import circle

NAN = float("nan")


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize(
    ("args", "kwargs", "words"),
    [
        ((NAN,), {}, "finite"),
        ((float("inf"),), {}, "finite"),
        (((1.0, NAN),), {}, "finite"),
        ((1.0,), {"lo": NAN}, "NaN"),
        ((1.0,), {"hi": (2.0, NAN)}, None),  # 2 components for a scalar: refused before
        ((5.0,), {"lo": 0.0, "hi": 1.0}, "outside its declared range [0, 1]"),
        (((0.5, 2.0),), {"lo": 0.0, "hi": 1.0}, "component 1"),
        ((-1.0,), {"lo": 0.0}, "outside"),
        ((9.0,), {"hi": 3.0}, "outside"),
    ],
)
def test_declaration_refused(args, kwargs, words):
    with pytest.raises(ParamError) as raised:
        dx.param(*args, **kwargs)
    if words:
        assert words in str(raised.value)


def test_declaration_in_range_and_infinite_bounds_accepted():
    assert dx.param(1.0, lo=1.0, hi=1.0).default == (1.0,)
    assert dx.param(3.0, lo=-float("inf"), hi=float("inf")).default == (3.0,)


def test_bad_default_in_a_shader_file_names_the_line(capsys, tmp_path):
    path = tmp_path / "bad.py"
    path.write_text(
        "import dirax as dx\n\n"
        "@dx.program(params={'r': dx.param(500.0, lo=1, hi=160)})\n"
        "def bad(x, y, p):\n    return x - p.r\n"
    )
    code, _, err = run(capsys, "info", str(path))
    assert code == 2 and "Traceback" not in err
    assert "ParamError" in err and "'r'" in err and "outside its declared range" in err


@pytest.mark.parametrize("size", ["-5x10", "10x-5", "-5x-5"])
def test_negative_size_as_separate_argument(capsys, tmp_path, size):
    # `--size -5x10` used to reach argparse as an option ("expected one argument")
    code, _, err = run(capsys, "render", "circle", "--size", size, "-o", str(tmp_path / "a.png"))
    assert code == 2
    assert err.startswith("dirax: error: --size: width and height must be at least 1"), err
    assert repr(size) in err


def test_negative_size_same_message_as_zero(capsys, tmp_path):
    out = str(tmp_path / "a.png")
    _, _, zero = run(capsys, "render", "circle", "--size", "0x10", "-o", out)
    _, _, negative = run(capsys, "render", "circle", "--size", "-5x10", "-o", out)
    assert zero.replace("'0x10'", "S") == negative.replace("'-5x10'", "S")


@pytest.mark.parametrize("name", ["x.png", "x.jpg", "x", "x.py"])
def test_export_glsl_refuses_non_glsl_suffix(capsys, tmp_path, name):
    target = tmp_path / name
    code, _, err = run(capsys, "export", "circle", "--glsl", "-o", str(target))
    assert code == 2 and err.startswith("dirax: error: -o:") and ".glsl" in err
    assert not target.exists()


@pytest.mark.parametrize("name", ["x.glsl", "x.frag", "X.GLSL"])
def test_export_glsl_accepts_glsl_suffixes(capsys, tmp_path, name):
    code, out, _ = run(capsys, "export", "circle", "--glsl", "-o", str(tmp_path / name))
    assert code == 0 and "wrote" in out


@pytest.mark.parametrize("values", [[1, 2], (1, 2), "r=3", 3.0])
def test_params_not_a_dict(values):
    with pytest.raises(ParamError, match="are a dict from name to value") as raised:
        circle.render(4, 4, values, backend="numpy")
    assert isinstance(raised.value, DiraxError)


def test_params_not_a_dict_gradient_map():
    with pytest.raises(ParamError, match="dict"):
        circle.gradient_map([1, 2], "r", 4, 4, method="ad", backend="numpy")


# ---- the view server ----------------------------------------------------------------------


@pytest.fixture
def circle_server(tmp_path):
    from dirax.view import ViewSession
    from tests.view.conftest import CIRCLE, Running, fit_folder

    folder = fit_folder(tmp_path / "fit", "circle", CIRCLE)
    lines: list[str] = []
    running = Running(ViewSession.load(str(folder), None, None))
    running.server.log = lines.append
    yield running, folder, lines
    running.close()


def _raw_post(url: str, body: bytes, length: int, shut: bool) -> tuple[int, dict]:
    host, port = url.removeprefix("http://").rstrip("/").split(":")
    with socket.create_connection((host, int(port)), timeout=20) as conn:
        head = (
            f"POST /params HTTP/1.1\r\nHost: {host}:{port}\r\nContent-Type: application/json\r\n"
            f"Content-Length: {length}\r\n\r\n"
        ).encode()
        conn.sendall(head + body)
        if shut:
            conn.shutdown(socket.SHUT_WR)  # the client stops sending: the body ends early
        response = http.client.HTTPResponse(conn)
        response.begin()
        return response.status, json.loads(response.read())


@pytest.mark.parametrize("shut", [True, False], ids=["client-closed", "client-stalled"])
def test_short_post_body_is_refused_not_saved(circle_server, shut):
    running, folder, _ = circle_server
    before = (folder / "params.json").read_bytes()
    body = b'{"r": 40}'  # valid JSON on its own: a truncated body must not pass for a whole one
    started = time.monotonic()
    status, answer = _raw_post(running.url, body, len(body) + 20, shut)
    assert status == 400 and "Content-Length" in answer["error"]
    assert (folder / "params.json").read_bytes() == before
    assert time.monotonic() - started < 15  # BODY_TIMEOUT, not the connection's 30 s


@pytest.mark.parametrize("error", [BrokenPipeError, ConnectionResetError, TimeoutError])
def test_client_going_away_prints_no_traceback(circle_server, capsys, error):
    # what socketserver calls when a handler raised (a write to a closed connection): the
    # exception is the one being handled
    running, _, lines = circle_server
    try:
        raise error("the client went away")
    except error:
        running.server.handle_error(None, ("127.0.0.1", 4242))
    err = capsys.readouterr().err
    assert "Traceback" not in err and error.__name__ not in err
    assert lines and "went away" in lines[-1]


def test_other_handler_errors_still_reported(circle_server, capsys):
    running, _, _ = circle_server
    try:
        raise ValueError("a bug of the server")
    except ValueError:
        running.server.handle_error(None, ("127.0.0.1", 4242))
    assert "ValueError" in capsys.readouterr().err
