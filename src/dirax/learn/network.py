"""The image network of ch. 6 (§6.4.1, Fig. 6.3; spec §3.1) in Flax NNX, and capacity matching.

Sits at the top of `dirax.learn`: it sees only arrays (B, H, W, N) -> (B, H', W', 3). Layers:

    1      1x1  N -> K, linear, no bias                 (feature reduction)
    2-4    1x1  K -> 48, 48 -> 48, 48 -> 48             LeakyReLU 0.2
    5-9    3x3  48 -> 48, dilations 1, 2, 4, 8, 1       LeakyReLU 0.2
    10-12  1x1  48 -> 48                                LeakyReLU 0.2
    13     1x1  48 -> 3, linear                          (output)

The 3x3 layers use VALID padding (spec §3.1 [C]), so the output is 2·MARGIN pixels smaller
than the input on each axis: receptive field 1 + 2·(1+2+4+8+1) = 33, MARGIN = 16.

Capacity matching (spec §3.2): only layers 1 and 2 depend on (N, K) and layer 1 has no bias,
so  weights(N, K) = N·K + 48·K + const,  and a baseline with n_x inputs matches a model with
N inputs at K = 48 when  K_x = round(48·(N + 48) / (n_x + 48)).
"""

from __future__ import annotations

import numpy as np

WIDTH = 48
DILATIONS = (1, 2, 4, 8, 1)
MARGIN = sum(DILATIONS)  # pixels lost on each side by the VALID 3x3 stack
RECEPTIVE_FIELD = 1 + 2 * MARGIN
LEAK = 0.2


def matched_width(n_target: int, n_baseline: int, width: int = WIDTH) -> int:
    """K_x = round(w·(N + w) / (n_x + w)): the first-layer width that gives a baseline with
    `n_baseline` input channels the weight count of a model with `n_target` inputs and K = w."""
    return int(round(width * (n_target + width) / (n_baseline + width)))


def _nnx():
    from flax import nnx

    return nnx


def identity_init(key, shape, dtype=np.float32):
    """ "Identity" initialisation (spec §3.1 [C]): a conv kernel (kh, kw, in, out) that copies
    input channel i to output channel i through its centre tap, zero elsewhere. Layer 1 gets
    `colour_copy_init` instead, so the first 3 input channels (the colour, which every
    layout puts first) reach the first 3 features unchanged at the start of training."""
    import jax.numpy as jnp

    kh, kw, c_in, c_out = shape
    kernel = np.zeros(shape, np.float32)
    for i in range(min(c_in, c_out)):
        kernel[kh // 2, kw // 2, i, i] = 1.0
    return jnp.asarray(kernel, dtype)


COLOUR_CHANNELS = 3


def colour_copy_init(key, shape, dtype=np.float32):
    """Layer 1's start (spec §3.1 [C]: "initialized to copy the RGB channels into its first 3
    outputs"): the colour, first in every layout, is copied; every other input starts at 0.
    Copying the first 48 inputs instead, as `identity_init` would, fed 45 trace values at
    full weight into the trunk of the trace model only, while a baseline with 5 inputs got
    its colour and 2 offsets: measured on mandelbrot, seed 0, 100 steps, trace − RGB went
    from −1.24 dB to −0.76 dB with this start."""
    import jax.numpy as jnp

    kernel = np.zeros(shape, np.float32)
    for i in range(min(COLOUR_CHANNELS, shape[2], shape[3])):
        kernel[..., i, i] = 1.0
    return jnp.asarray(kernel, dtype)


def build_network(n_in: int, k: int, seed: int, width: int = WIDTH, init=identity_init):
    """The Fig. 6.3 network for `n_in` input channels and first-layer width `k`; every layer
    but the output (Flax's default, Xavier-like) starts from `init` (None: Flax's default),
    layer 1 from `colour_copy_init` when `init` is the identity."""
    nnx = _nnx()
    kw = {} if init is None else {"kernel_init": init}
    reduce_kw = {"kernel_init": colour_copy_init} if init is identity_init else kw

    class TraceNet(nnx.Module):  # type: ignore[name-defined]
        """Fig. 6.3: reduction, 3 1x1, 5 dilated 3x3, 3 1x1, output (13 convolutions)."""

        def __init__(self, rngs):
            self.reduce = nnx.Conv(n_in, k, (1, 1), use_bias=False, rngs=rngs, **reduce_kw)
            self.head_in = nnx.List(
                [nnx.Conv(c, width, (1, 1), rngs=rngs, **kw) for c in (k, width, width)]
            )
            self.dilated = nnx.List(
                [
                    nnx.Conv(
                        width, width, (3, 3), padding="VALID", kernel_dilation=d, rngs=rngs, **kw
                    )
                    for d in DILATIONS
                ]
            )
            self.head_out = nnx.List(
                [nnx.Conv(width, width, (1, 1), rngs=rngs, **kw) for _ in range(3)]
            )
            self.out = nnx.Conv(width, 3, (1, 1), rngs=rngs)

        def __call__(self, x):
            x = self.reduce(x)
            for layer in (*self.head_in, *self.dilated, *self.head_out):
                x = nnx.leaky_relu(layer(x), LEAK)
            return self.out(x)

    return TraceNet(nnx.Rngs(seed))


def abstract_network(n_in: int, k: int, width: int = WIDTH):
    """The network's structure without computing its initial weights (for counting them)."""
    nnx = _nnx()
    return nnx.eval_shape(lambda: build_network(n_in, k, 0, width))


def conv_layers(model) -> list:
    """The model's convolutions in order (13 for Fig. 6.3)."""
    return [model.reduce, *model.head_in, *model.dilated, *model.head_out, model.out]


def weight_count(model) -> int:
    """Trainable weights (kernels and biases)."""
    nnx = _nnx()
    state = nnx.state(model, nnx.Param)
    return int(sum(np.size(leaf) for leaf in _leaves(state)))


def _leaves(tree) -> list:
    import jax

    return jax.tree_util.tree_leaves(tree)


def state_arrays(model) -> dict[str, np.ndarray]:
    """The model's parameters as a flat name -> array dict (for an npz checkpoint)."""
    import jax

    nnx = _nnx()
    flat = jax.tree_util.tree_flatten_with_path(nnx.state(model, nnx.Param))[0]
    return {jax.tree_util.keystr(path): np.asarray(leaf) for path, leaf in flat}


def load_state_arrays(model, arrays: dict[str, np.ndarray]) -> None:
    """Put `state_arrays` output back into `model` (same architecture); raises KeyError or
    ValueError on a name or shape that does not fit."""
    import jax

    nnx = _nnx()
    state = nnx.state(model, nnx.Param)
    flat, treedef = jax.tree_util.tree_flatten_with_path(state)
    leaves = []
    for path, leaf in flat:
        value = arrays[jax.tree_util.keystr(path)]
        if value.shape != np.shape(leaf):
            raise ValueError(f"{jax.tree_util.keystr(path)}: {value.shape} != {np.shape(leaf)}")
        leaves.append(jax.numpy.asarray(value))
    nnx.update(model, jax.tree_util.tree_unflatten(treedef, leaves))
