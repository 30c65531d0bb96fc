"""The `dirax view` server over HTTP: /shader, strict checking of POST /params, saving, binding."""

from __future__ import annotations

import argparse
import json
import socket
import urllib.error
import urllib.request

import numpy as np
import pytest

from dirax.cli.main import main
from dirax.cli.view import add_parser as add_view_parsers
from dirax.errors import DiraxError
from dirax.loader import load_source, read_params
from dirax.view import ViewSession, make_server
from dirax.view.server import MAX_BODY
from tests.view.conftest import CIRCLE, fit_folder


def get(url: str):
    with urllib.request.urlopen(url, timeout=10) as response:
        return response.status, response.headers, response.read()


def post(url: str, body: bytes, headers=None) -> tuple[int, dict]:
    request = urllib.request.Request(
        url + "params",
        data=body,
        method="POST",
        headers={"Content-Type": "application/json", **(headers or {})},
    )
    try:
        with urllib.request.urlopen(request, timeout=10) as response:
            return response.status, json.loads(response.read())
    except urllib.error.HTTPError as error:
        return error.code, json.loads(error.read())


def test_shader_json_describes_the_exported_shader(circle_folder, serve):
    server = serve(circle_folder)
    status, headers, body = get(server.url + "shader")
    assert status == 200 and headers["Content-Type"].startswith("application/json")
    doc = json.loads(body)
    assert (doc["width"], doc["height"]) == (256, 256)
    assert doc["glsl"].startswith("#version 300 es")
    assert doc["glsl"].count(doc["animate"]) == 1
    assert [p["name"] for p in doc["params"]] == ["cx", "cy", "r", "color"]
    by_name = {p["name"]: p for p in doc["params"]}
    for name, p in by_name.items():
        assert f"uniform {'vec3' if name == 'color' else 'float'} {p['uniform']};" in doc["glsl"]
        assert p["value"] == CIRCLE[name]
    assert by_name["r"]["lo"] == [1.0] and by_name["r"]["hi"] == [160.0]
    assert by_name["color"]["size"] == 3 and by_name["color"]["range"] == [[0.0, 1.0]] * 3
    assert by_name["cx"]["dirac"] == [0] and by_name["color"]["dirac"] == []
    assert doc["save_to"] == str(circle_folder / "params.json")


def test_page_and_script_are_served_with_a_strict_policy(circle_folder, serve):
    server = serve(circle_folder)
    status, headers, page = get(server.url)
    assert status == 200 and b'<script src="/page.js">' in page and b"<canvas" in page
    assert "script-src 'self'" in headers["Content-Security-Policy"]
    assert b"http://" not in page and b"https://" not in page  # nothing from the internet
    status, headers, script = get(server.url + "page.js")
    assert status == 200 and headers["Content-Type"].startswith("text/javascript")
    assert b"webgl2" in script and b"eval(" not in script
    with pytest.raises(urllib.error.HTTPError) as missing:
        get(server.url + "nothing")
    assert missing.value.code == 404


BAD_BODIES = [
    (b'{"radius": 3}', "unknown parameter name(s) 'radius'"),
    (b'{"$removed": []}', "unknown parameter name(s) '$removed'"),
    (b'{"r": "40"}', "parameter 'r' must be a number"),
    (b'{"r": true}', "parameter 'r' must be a number"),
    (b'{"r": null}', "parameter 'r' must be a number"),
    (b'{"r": NaN}', "NaN is not a number the page may send"),
    (b'{"r": -Infinity}', "-Infinity is not a number"),
    (b'{"r": 1e999}', "must be a finite number"),
    (b'{"r": 500}', "r = 500 lies outside its range [1, 160]"),
    (b'{"color": [0.1, 0.2, 1.5]}', "color[2] = 1.5 lies outside its range [0, 1]"),
    (b'{"color": [0.1, 0.2]}', "'color' takes a list of 3 numbers, got 2 value(s)"),
    (b'{"color": 0.5}', "'color' takes a list of 3 numbers"),
    (b'{"r": [40]}', "parameter 'r' takes one number, got a list"),
    (b'{"color": [0.1, "x", 0.3]}', "color[1] must be a number"),
    (b'{"r": 40', "the body is not valid JSON"),
    (b"\xff\xfe", "the body is not valid JSON"),
    (b"__import__('os')", "the body is not valid JSON"),
    (b"[40]", "must be a JSON object"),
    (b"{}", "names no parameter"),
]


@pytest.mark.parametrize("body, message", BAD_BODIES, ids=[m for _, m in BAD_BODIES])
def test_bad_values_are_refused_and_nothing_is_written(circle_folder, serve, body, message):
    server = serve(circle_folder)
    before = (circle_folder / "params.json").read_bytes()
    status, answer = post(server.url, body)
    assert status == 400
    assert message in answer["error"]
    assert (circle_folder / "params.json").read_bytes() == before


def test_too_large_wrong_type_and_foreign_requests_are_refused(circle_folder, serve):
    server = serve(circle_folder)
    huge = b'{"r": ' + b" " * (2 * MAX_BODY) + b"40}"
    status, answer = post(server.url, huge)
    assert status == 413 and f"at most {MAX_BODY}" in answer["error"]
    status, answer = post(server.url, b'{"r": 40}', {"Content-Type": "text/plain"})
    assert status == 415 and "application/json" in answer["error"]
    status, answer = post(server.url, b'{"r": 40}', {"Origin": "http://evil.example"})
    assert status == 403 and "evil.example" in answer["error"]
    status, answer = post(server.url, b'{"r": 40}', {"Host": "evil.example:80"})
    assert status == 403  # a DNS rebinding page names its own host
    status, answer = post(server.url, b'{"r": 40}', {"Origin": server.url.rstrip("/")})
    assert status == 200


def test_a_valid_post_saves_params_that_render_reads(circle_folder, serve, tmp_path):
    server = serve(circle_folder)
    status, answer = post(server.url, b'{"r": 40, "color": [1, 0.5, 0.25]}')
    assert status == 200 and answer["ok"] and answer["names"] == ["color", "r"]
    path = circle_folder / "params.json"
    saved = read_params(str(path))
    assert saved == {**CIRCLE, "r": 40.0, "color": [1.0, 0.5, 0.25]}
    assert not list(circle_folder.glob("*.tmp"))  # written through a temporary file
    assert json.loads(get(server.url + "params")[2]) == saved
    assert json.loads(get(server.url + "shader")[2])["params"][2]["value"] == 40.0
    png = tmp_path / "saved.png"
    args = ["render", "circle", "--params", str(path), "--size", "32x32", "-o", str(png)]
    assert main(args) == 0 and png.is_file()


def test_pruned_components_stay_pruned_after_a_save(tmp_path, serve):
    program, defaults, _ = load_source("olympic_rings_5")
    from dirax.dsl.params import resolve

    values = {k: v.tolist() for k, v in resolve(program.params, defaults, "x").items()}
    values = {s.name: values[s.name] if s.is_vector else values[s.name][0] for s in program.params}
    folder = fit_folder(tmp_path / "rings", "olympic_rings_5", {**values, "$removed": ["ring1"]})
    server = serve(folder)
    doc = json.loads(get(server.url + "shader")[2])
    assert doc["removed"] == ["ring1"]
    assert not any(p["name"].startswith("ring1_") for p in doc["params"])
    status, _ = post(server.url, b'{"ring0_radius": 99}')
    assert status == 200
    saved = read_params(str(folder / "params.json"))
    assert saved["$removed"] == ["ring1"] and saved["ring0_radius"] == 99.0
    assert saved["ring1_radius"] == values["ring1_radius"]  # unused values are kept
    program, params, _ = load_source(str(folder))
    assert program.removed == {"ring1"} and params["ring0_radius"] == 99.0


def test_save_path_for_a_builtin(tmp_path, serve):
    target = tmp_path / "mine.json"
    server = serve("circle", save=target)
    assert post(server.url, b'{"cx": 12}')[0] == 200
    assert read_params(str(target))["cx"] == 12.0
    with pytest.raises(DiraxError, match="does not exist"):
        ViewSession.load("circle", save=str(tmp_path / "no" / "params.json"))


def test_binds_to_loopback_only(circle_folder, serve):
    server = serve(circle_folder)
    assert server.server.server_address[0] == "127.0.0.1"
    assert server.server.socket.family == socket.AF_INET
    port = server.server.server_port
    try:  # another address of this machine, if it has one, must not answer
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            probe.connect(("192.0.2.1", 9))  # no packet is sent; picks the outgoing address
            address = probe.getsockname()[0]
    except OSError:
        address = "0.0.0.0"
    if address.startswith("127.") or address == "0.0.0.0":
        pytest.skip("this machine has no address outside the loopback interface")
    with pytest.raises(OSError), socket.create_connection((address, port), timeout=2):
        pass


def test_port_in_use_is_a_clear_error(circle_folder):
    session = ViewSession.load(str(circle_folder))
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(DiraxError, match=f"port {port} on 127.0.0.1 is in use") as error:
            make_server(session, port)
        assert "--port 0" in str(error.value)
        parser = argparse.ArgumentParser()
        add_view_parsers(parser.add_subparsers())
        args = parser.parse_args(["view", str(circle_folder), "--port", str(port), "--no-browser"])
        with pytest.raises(DiraxError, match="--port N, or --port 0"):
            args.run(args, None)
    with pytest.raises(DiraxError, match="0 to 65535"):
        make_server(session, 70000)


def test_sources_that_are_not_there(tmp_path):
    with pytest.raises(DiraxError, match="neither a built-in"):
        ViewSession.load(str(tmp_path / "missing"))
    fit_folder(tmp_path / "bad", "circle", {"r": "big"})
    with pytest.raises(DiraxError, match="params.json"):
        ViewSession.load(str(tmp_path / "bad"))
    assert np.isfinite(ViewSession.load("circle").values["r"]).all()


SHADER_FILE = """
import dirax as dx


@dx.program(params={"gain": dx.param(2.0), "w": dx.param((0.1, 0.2, 0.3, 0.4, 0.5), lo=0, hi=1)})
def weights(x, y, p):
    return dx.select(x < 10.0, p.w[0] * p.gain, p.w[4])
"""


def test_unbounded_parameters_get_a_finite_slider_and_take_any_finite_value(tmp_path, serve):
    shader = tmp_path / "weights.py"
    shader.write_text(SHADER_FILE, encoding="utf-8")
    server = serve(shader, save=tmp_path / "saved.json")
    doc = json.loads(get(server.url + "shader")[2])  # valid JSON: no Infinity in it
    gain, w = doc["params"]
    assert gain["lo"] == [None] and gain["hi"] == [None] and gain["range"] == [[0.0, 4.0]]
    assert w["size"] == 5 and f"uniform float {w['uniform']}[5];" in doc["glsl"]
    assert post(server.url, b'{"gain": -1e30, "w": [0, 0, 0, 0, 1]}')[0] == 200
    assert read_params(str(tmp_path / "saved.json")) == {"gain": -1e30, "w": [0, 0, 0, 0, 1.0]}
