"""The RaymarchingLoop primitive on the two sphere-traced built-ins: renders and gradient maps.

Draws `tf_raymarch` and `siggraph_logo` at their defaults, and for one geometry parameter of
each the per-pixel gradient of the picture (summed over RGB) three ways: the primitive's
implicit-function-theorem rule (Aδ, `gradient="implicit"`), Aδ through the unrolled 64-step
loop (`gradient="unrolled"`) and central differences of a 4x supersampled render (the
reference). Writes docs/images/raymarch_<shader>.png (render | implicit | unrolled | FD) and
docs/images/raymarch_renders.png. NumPy backend, 128x128: about a minute on 2 cores.

    python examples/raymarch_gradients.py [--size 128] [--out docs/images]
"""

from __future__ import annotations

import argparse
import importlib
from pathlib import Path

import numpy as np
from PIL import Image

from dirax.gradients import gradient_map
from dirax.optimize.space import resampled

CASES = {"tf_raymarch": ("box1_half", 1), "siggraph_logo": ("cone_angle", None)}


def _rgb(image: np.ndarray) -> Image.Image:
    return Image.fromarray((np.clip(image, 0.0, 1.0) * 255).astype(np.uint8))


def _signed(field: np.ndarray, scale: float) -> Image.Image:
    """Blue negative, red positive, white zero, on one shared scale."""
    t = np.clip(field / scale, -1.0, 1.0)
    rgb = np.ones((*field.shape, 3))
    rgb[..., 1] -= np.abs(t)
    rgb[..., 0] -= np.maximum(-t, 0.0)
    rgb[..., 2] -= np.maximum(t, 0.0)
    return _rgb(rgb)


def panels(name: str, size: int, supersample: int = 4):
    module = importlib.import_module(f"dirax.shaders.{name}")
    param, index = CASES[name]
    implicit = resampled(module.build(), (size, size))
    unrolled = resampled(module.build(gradient="unrolled"), (size, size))
    fine = resampled(module.build(), (size * supersample, size * supersample))

    def pick(g):
        g = g.sum(axis=2)  # over RGB
        return g[..., index] if index is not None else g

    maps = [
        pick(gradient_map(p, {}, param, (size, size), backend="numpy"))
        for p in (implicit, unrolled)
    ]
    step = 0.02
    fd = pick(
        gradient_map(fine, {}, param, (size * 4, size * 4), method="fd", step=step, backend="numpy")
    )
    fd = fd.reshape(size, supersample, size, supersample).sum(axis=(1, 3)) / supersample**2
    render = implicit.render(size, size, backend="numpy")
    return render, maps[0], maps[1], fd, param


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=128)
    parser.add_argument("--out", type=Path, default=Path("docs/images"))
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    renders = []
    for name in CASES:
        render, ours, unrolled, fd, param = panels(name, args.size)
        scale = np.percentile(np.abs(fd[fd != 0]), 95) if np.any(fd) else 1.0
        row = [_rgb(render), _signed(ours, scale), _signed(unrolled, scale), _signed(fd, scale)]
        sheet = Image.new("RGB", (args.size * 4 + 12, args.size), (255, 255, 255))
        for k, im in enumerate(row):
            sheet.paste(im, (k * (args.size + 4), 0))
        sheet.save(args.out / f"raymarch_{name}.png")
        renders.append(render)
        print(
            f"{name} d/d{param}: sums implicit {ours.sum():.1f}, unrolled {unrolled.sum():.1f}, "
            f"FD (4x supersampled) {fd.sum():.1f}"
        )
    _rgb(np.concatenate(renders, axis=1)).save(args.out / "raymarch_renders.png")


if __name__ == "__main__":
    main()
