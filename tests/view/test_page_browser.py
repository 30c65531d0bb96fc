"""The `dirax view` page in a real headless Chromium (WebGL2 on SwiftShader), driven by
Playwright: the first frame matches the JAX render, sliders and animate() change the picture,
a bad animate() shows the GLSL error and keeps the last good shader, Save writes params.json.

Set DIRAX_VIEW_SCREENSHOT=docs/images/view.png to keep the screenshot of the page.
"""

from __future__ import annotations

import base64
import io
import os
import shutil
import time

import numpy as np
import pytest

from dirax.loader import read_params
from dirax.optimize.images import psnr
from dirax.shaders import circle
from tests.view.conftest import CIRCLE

CHROMIUM = "/usr/bin/chromium"
HINT = (
    "install with `apt-get install -y chromium` and `pip install playwright` "
    "(no browser download needed: the test uses /usr/bin/chromium)"
)
ARGS = [
    "--headless=new",
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--no-first-run",
]
MIN_PSNR = 35.0
INVERT = "vec4 animate(vec4 color, vec2 pos, float t) {\n    return vec4(1.0 - color.rgb, 1.0);\n}"


@pytest.fixture(scope="module")
def browser():
    sync_api = pytest.importorskip("playwright.sync_api", reason=f"no playwright: {HINT}")
    if not (os.path.isfile(CHROMIUM) or shutil.which("chromium")):
        pytest.skip(f"no chromium: {HINT}")
    with sync_api.sync_playwright() as playwright:
        chromium = playwright.chromium.launch(
            executable_path=CHROMIUM if os.path.isfile(CHROMIUM) else shutil.which("chromium"),
            args=ARGS,
        )
        yield chromium
        chromium.close()


def open_page(browser, url: str, **options):
    """A tab showing the page, its first frame drawn; fails on page errors."""
    tab = browser.new_page(viewport={"width": 1100, "height": 720}, **options)
    problems = []
    tab.on("pageerror", lambda error: problems.append(str(error)))
    tab.goto(url)
    deadline = time.monotonic() + 20  # polled from here: the page's policy forbids eval
    state = None
    while time.monotonic() < deadline:
        state = tab.evaluate(
            "[window.diraxView.ready, window.diraxView.error, window.diraxView.frames]"
        )
        if state[1] is not None or (state[0] and state[2] > 0):
            break
        time.sleep(0.05)
    assert state is not None and state[1] is None and state[2] > 0, state
    return tab, problems


@pytest.fixture
def page(browser, circle_folder, serve):
    """The page of a circle fit, its content policy bypassed for the tests' probes."""
    tab, problems = open_page(browser, serve(circle_folder).url, bypass_csp=True)
    yield tab
    tab.close()
    assert not problems


def test_page_runs_under_its_content_policy(browser, circle_folder, serve):
    tab, problems = open_page(browser, serve(circle_folder).url)
    assert tab.evaluate("window.diraxView.compiles") == 1
    assert tab.locator("#sliders input[type=range]").count() == 6
    tab.close()
    assert not problems


def pixels(page) -> np.ndarray:
    """The canvas as drawn last, an (H, W, 3) float array in [0, 1]."""
    from PIL import Image

    url = page.evaluate("document.getElementById('view').toDataURL('image/png')")
    data = base64.b64decode(url.split(",", 1)[1])
    return np.asarray(Image.open(io.BytesIO(data)).convert("RGB"), np.float64) / 255.0


def jax_render(params) -> np.ndarray:
    return np.asarray(circle.render(256, 256, params), np.float64)


def move_slider(page, element_id: str, value: float) -> None:
    frames = page.evaluate("window.diraxView.frames")
    page.evaluate(
        """([id, value]) => {
            const slider = document.getElementById(id);
            slider.value = String(value);
            slider.dispatchEvent(new Event("input", {bubbles: true}));
        }""",
        [element_id, value],
    )
    page.wait_for_function(f"window.diraxView.frames > {frames}")


def edit_animate(page, text: str) -> None:
    """Type `text` into the animate box and wait for the recompile (and its frame if good)."""
    frames, compiles = page.evaluate("[window.diraxView.frames, window.diraxView.compiles]")
    page.evaluate("document.getElementById('compile-status').textContent = ''")
    page.fill("#animate", text)  # an input event, then a recompile 250 ms later
    page.wait_for_function("document.getElementById('compile-status').textContent !== ''")
    if page.evaluate("window.diraxView.compiles") > compiles:
        page.wait_for_function(f"window.diraxView.frames > {frames}")


def test_first_frame_matches_the_jax_render(page):
    got = pixels(page)
    assert got.shape == (256, 256, 3)
    assert got.std() > 0.1  # not blank: a disc on black
    quality = psnr(got, jax_render(CIRCLE))
    print(f"first frame against JAX: PSNR {quality:.1f} dB")
    assert quality >= MIN_PSNR


def test_sliders_animate_and_save(page, circle_folder, tmp_path):
    first = pixels(page)
    assert page.locator("#sliders input[type=range]").count() == 6  # cx, cy, r, color x3
    assert "r" in page.inner_text("label[for=param-p_r-0]")
    move_slider(page, "param-p_r-0", 80)
    move_slider(page, "param-p_color-1", 0.1)
    moved = {**CIRCLE, "r": 80.0, "color": [0.2, 0.1, 0.9]}
    after = pixels(page)
    assert np.abs(after - first).max() > 0.5
    quality = psnr(after, jax_render(moved))
    print(f"after moving two sliders: PSNR {quality:.1f} dB")
    assert quality >= MIN_PSNR
    page.screenshot(path=str(tmp_path / "view.png"))
    if os.environ.get("DIRAX_VIEW_SCREENSHOT"):
        page.screenshot(path=os.environ["DIRAX_VIEW_SCREENSHOT"])

    edit_animate(page, INVERT)
    assert page.evaluate("window.diraxView.compiles") == 2
    inverted = pixels(page)
    quality = psnr(inverted, 1.0 - jax_render(moved))
    print(f"inverted by animate(): PSNR {quality:.1f} dB")
    assert quality >= MIN_PSNR

    edit_animate(page, INVERT.replace("color.rgb", "colour.rgb"))
    assert "colour" in page.inner_text("#errors")
    assert "line 2 of the box" in page.inner_text("#errors")
    assert page.evaluate("window.diraxView.compiles") == 2
    move_slider(page, "param-p_cx-0", 150.5)  # still drawn with the last good shader
    assert psnr(pixels(page), inverted) >= 60

    page.click("#save")
    page.wait_for_function("window.diraxView.saved !== null")
    assert page.evaluate("window.diraxView.saved.status") == 200
    assert "saved 4 parameter(s)" in page.inner_text("#save-status")
    saved = read_params(str(circle_folder / "params.json"))
    assert saved["r"] == 80.0 and saved["color"] == pytest.approx([0.2, 0.1, 0.9])
    assert saved["cx"] == 150.5 and saved["cy"] == CIRCLE["cy"]


def test_time_control_drives_itime(page):
    edit_animate(page, INVERT.replace("1.0 - color.rgb", "vec3(fract(t))"))
    move_slider(page, "time", 0.5)
    assert np.allclose(pixels(page), 0.5, atol=1 / 255)
    page.click("#play")
    page.wait_for_function("window.diraxView.time > 0.6 || window.diraxView.time < 0.5")
    page.click("#play")
    assert page.inner_text("#play") == "Play"


def test_array_and_unbounded_parameters_render(browser, serve, tmp_path):
    from dirax.loader import load_program
    from tests.view.test_server import SHADER_FILE

    shader = tmp_path / "weights.py"
    shader.write_text(SHADER_FILE, encoding="utf-8")
    tab, problems = open_page(browser, serve(shader, save=tmp_path / "p.json").url, bypass_csp=True)
    move_slider(tab, "param-p_w-4", 0.75)  # a float[5] uniform
    move_slider(tab, "param-p_gain-0", 3.0)  # no declared range: the slider spans 0..4
    program = load_program(str(shader))
    expected = np.asarray(program.render(256, 256, {"gain": 3.0, "w": [0.1, 0.2, 0.3, 0.4, 0.75]}))
    got = pixels(tab)
    assert psnr(got, np.repeat(expected[..., None], 3, axis=-1)) >= MIN_PSNR
    tab.close()
    assert not problems
