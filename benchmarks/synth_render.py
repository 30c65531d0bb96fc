"""Render throughput of the Figure 4.1 FM synth on JAX, the cost of its Aδ gradient in forward
renders, and SynthAX (the closest JAX peer) rendering an FM voice in the same run.

    PYTHONPATH=src python benchmarks/synth_render.py [--seconds 1.0] [--rate 16000] [--reps 10]

Prints one JSON object: times are medians over --reps calls of jitted functions, after one warm
call (compile time is reported apart). "x real time" = clip seconds / wall seconds. Every time
is also measured in this process's CPU seconds (`*_cpu_s`, all its threads: what the call
costs whatever else the machine runs; on an otherwise idle machine the wall time is at most
about that), and `--fit-step` adds the batched step of `dirax synth-fit` (8 restarts, Aδ):
trace, XLA compile and one iteration, the profile of the default run.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import jax
import jax.numpy as jnp
import numpy as np

import dirax as dx
from dirax.audio import fm_synth, random_start

CPU_TIMES: dict[int, float] = {}  # id(fn) -> median CPU seconds of its last `timed` call


def timed(fn, *args, reps: int) -> tuple[float, float]:
    """(first call incl. compile, median of the next `reps`) in wall seconds; the median in
    CPU seconds goes to CPU_TIMES[id(fn)]."""
    start = time.perf_counter()
    jax.block_until_ready(fn(*args))
    first = time.perf_counter() - start
    times, cpu = [], []
    for _ in range(reps):
        start, start_cpu = time.perf_counter(), time.process_time()
        jax.block_until_ready(fn(*args))
        times.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    CPU_TIMES[id(fn)] = float(np.median(cpu))
    return first, float(np.median(times))


def dirax_numbers(options: dict, seconds: float, rate: int, reps: int, restarts: int) -> dict:
    synth = fm_synth(options, rate=rate, duration=seconds)
    samples = round(seconds * rate)
    params = {k: jnp.asarray(v, jnp.float32) for k, v in random_start(synth, 0).items()}
    out = {"options": options, "params": synth.param_count, "samples": samples}
    for method in ("adelta", "ad"):
        f = dx.jax_function(synth, shape=(samples,), method=method)
        forward = jax.jit(f)
        grad = jax.jit(jax.grad(lambda p, f=f: jnp.sum(f(p) ** 2)))
        compile_fwd, t_fwd = timed(forward, params, reps=reps)
        compile_grad, t_grad = timed(grad, params, reps=reps)
        cpu_fwd, cpu_grad = CPU_TIMES[id(forward)], CPU_TIMES[id(grad)]
        out[method] = {
            "forward_s": t_fwd,
            "x_real_time": seconds / t_fwd,
            "gradient_s": t_grad,
            "gradient_in_forward_renders": t_grad / t_fwd,
            "forward_cpu_s": cpu_fwd,
            "x_real_time_cpu": seconds / cpu_fwd,
            "gradient_in_forward_renders_cpu": cpu_grad / cpu_fwd,
            "first_call_s": {"forward": compile_fwd, "gradient": compile_grad},
        }
    batch = {k: jnp.stack([v] * restarts) for k, v in params.items()}
    batched = jax.jit(jax.vmap(dx.jax_function(synth, shape=(samples,))))
    _, t_batch = timed(batched, batch, reps=reps)
    out["batched"] = {
        "restarts": restarts,
        "s": t_batch,
        "x_real_time": restarts * seconds / t_batch,
    }
    return out


def synthax_numbers(seconds: float, rate: int, reps: int) -> dict:
    """SynthAX's own `Voice` and an FM voice of its modules (4 sine modulators into an FM
    carrier, ADSR on the amplitude), rendered with `jax.jit(module.apply)`."""
    try:
        import synthax
        from synthax.config import SynthConfig
        from synthax.synth import Voice
    except ImportError as error:
        return {"skipped": f"synthax is not installed ({error})"}
    config = SynthConfig(batch_size=1, sample_rate=rate, buffer_size_seconds=seconds)
    out = {"version": getattr(synthax, "__version__", "0.2.2")}
    for name, synth in (("Voice", Voice(config=config)), ("FM4", _fm_voice(config))):
        params = synth.init(jax.random.PRNGKey(0))
        render = jax.jit(synth.apply)
        compile_s, t = timed(render, params, reps=reps)
        grad = jax.jit(jax.grad(lambda p, s=synth: jnp.sum(s.apply(p) ** 2)))
        _, t_grad = timed(grad, params, reps=reps)
        cpu, cpu_grad = CPU_TIMES[id(render)], CPU_TIMES[id(grad)]
        out[name] = {
            "forward_s": t,
            "x_real_time": seconds / t,
            "gradient_in_forward_renders": t_grad / t,
            "forward_cpu_s": cpu,
            "x_real_time_cpu": seconds / cpu,
            "gradient_in_forward_renders_cpu": cpu_grad / cpu,
            "first_call_s": compile_s,
        }
    return out


def fit_step_numbers(seconds: float, rate: int, restarts: int, reps: int) -> dict:
    """The batched Aδ step of `dirax synth-fit fm` (the default run's loop body) on a tone of
    `seconds`: dirax trace + lowering, XLA compile, first run, then one iteration (median of
    `reps`), each in wall and CPU seconds."""
    from dirax.audio import procedure
    from dirax.audio.losses import SpectralLoss

    samples = round(seconds * rate)
    t = np.arange(samples) / rate
    target = (0.5 * np.sin(2 * np.pi * 262.0 * t) * np.exp(-4 * t)).astype(np.float32)
    synth = fm_synth(rate=rate, duration=seconds)
    config = procedure.AudioFitConfig(samples=samples, rate=rate, restarts=restarts).validate()
    objective = procedure.Objective(
        procedure.SynthModel(synth, samples, "adelta"), SpectralLoss.of(target, rate), config
    )
    clock = {"wall": time.perf_counter, "cpu": time.process_time}
    marks = {k: [f()] for k, f in clock.items()}

    def mark():
        for k, f in clock.items():
            marks[k].append(f())

    inits = objective.space.random_inits(restarts, np.random.default_rng(1))
    state = procedure.initial_state(objective, inits)  # compiles and runs the loss evaluation
    mark()
    u, opt_state = procedure.device_state(objective, state)
    example = (
        u,
        opt_state,
        jnp.ones(restarts, dtype=bool),
        jnp.zeros(restarts, jnp.uint32),
        jax.random.split(jax.random.PRNGKey(0), restarts),
        jnp.ones(3, jnp.float32),
    )
    lowered = objective.step.lower(*example)
    mark()
    compiled = lowered.compile()
    mark()
    jax.block_until_ready(compiled(*example))
    mark()
    for _ in range(reps):
        jax.block_until_ready(compiled(*example))
    mark()
    out = {"restarts": restarts, "samples": samples}
    for k, m in marks.items():
        d = np.diff(m)
        out[k] = {
            "initial_evaluation_s": d[0],
            "trace_s": d[1],
            "xla_compile_s": d[2],
            "first_run_s": d[3],
            "iteration_s": d[4] / reps,
        }
    return out


def _fm_voice(config):
    from synthax.modules.amplifiers import VCA
    from synthax.modules.control import ControlRateUpsample
    from synthax.modules.envelopes import ADSR
    from synthax.modules.keyboard import MonophonicKeyboard
    from synthax.modules.mixers import AudioMixer
    from synthax.modules.oscillators import FmVCO, SineVCO
    from synthax.synth import BaseSynth

    class FM4(BaseSynth):
        def setup(self):
            self.keyboard = MonophonicKeyboard(config=self.config)
            self.adsr = ADSR(config=self.config)
            self.upsample = ControlRateUpsample(config=self.config)
            self.modulators = [SineVCO(config=self.config) for _ in range(4)]
            self.mix = AudioMixer(config=self.config, n_input=4)
            self.carrier = FmVCO(config=self.config)
            self.vca = VCA(config=self.config)

        def __call__(self, *args, **kwargs):
            midi_f0, note_on = self.keyboard()
            envelope = self.upsample(self.adsr(note_on))
            mods = [m(midi_f0) for m in self.modulators]
            return self.vca(self.carrier(midi_f0, self.mix(*mods)), envelope)

    return FM4(config=config)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=1.0)
    parser.add_argument("--rate", type=int, default=16000)
    parser.add_argument("--reps", type=int, default=10)
    parser.add_argument("--restarts", type=int, default=8)
    parser.add_argument("--fit-step", action="store_true", help="also profile the fit's step")
    args = parser.parse_args()
    report = {
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs visible",
        "jax": jax.__version__,
        "clip_s": args.seconds,
        "rate": args.rate,
        "dirax_base": dirax_numbers({}, args.seconds, args.rate, args.reps, args.restarts),
        "dirax_full": dirax_numbers(
            {"noise": True, "noise_adsr": "own", "am": True, "exp_release": True},
            args.seconds,
            args.rate,
            args.reps,
            args.restarts,
        ),
        "synthax": synthax_numbers(args.seconds, args.rate, args.reps),
    }
    if args.fit_step:
        report["fit_step"] = fit_step_numbers(args.seconds, args.rate, args.restarts, args.reps)
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
