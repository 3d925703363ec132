#!/usr/bin/env python
"""Per-step latency of the exported actors (TorchScript, ONNX Runtime) next to ``model.predict``
and the numpy observation builder, one thread, in one run.

    python benchmarks/export_latency.py --out docs/benchmarks/export_latency.json
    python benchmarks/export_latency.py --ctde logs/matd3/QuadrotorMARL-v0_1/QuadrotorMARL-v0.zip

Models: CTDE MATD3 (translation [16, 16], yaw [8, 8]) and CAPS-TD3 SARL ([16, 16]), the paper's
networks, freshly initialized unless a trained .zip is given (an MLP's latency does not depend on
its weights). Each is exported in both formats. Every call is timed on its own, the cases
interleaved call by call, so a busy machine preempting the process lands in the tail, not in the
median: medians of single calls are reported, with the 90th percentile. The observation inputs
cycle through states of a real flight.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from datetime import date
from pathlib import Path
from typing import Callable

import gymnasium as gym
import numpy as np
import torch as th

import sb3_quadmarl
from sb3_quadmarl import CAPSTD3, MATD3
from sb3_quadmarl.deploy import export, load_export, load_source
from sb3_quadmarl.envs.observation_builder import ObservationBuilder, ObservationConfig

MODELS = {"ctde": ("QuadrotorMARL-v0", MATD3, {"mode": "ctde"}), "sarl": ("QuadrotorSARL-v0", CAPSTD3, {})}
FORMATS = ("torchscript", "onnx")


def _model_zip(name: str, given: Path | None, folder: Path) -> Path:
    if given is not None:
        return given
    env_id, cls, kwargs = MODELS[name]
    path = folder / f"{name}.zip"
    cls("MlpPolicy", gym.make(env_id), seed=0, **kwargs).save(path)
    return path


def _flight(env_id: str, model, steps: int) -> tuple[np.ndarray, list]:
    """Joint observations and sensed states of ``steps`` control periods flown by ``model``."""
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0)
    observations, states = [], []
    for _ in range(steps):
        observations.append(obs)
        states.append(env.unwrapped.sensed_state)
        obs, _, terminated, truncated, _ = env.step(model.predict(obs, deterministic=True)[0])
        if terminated or truncated:
            obs, _ = env.reset()
    return np.array(observations), states


def time_interleaved(cases: dict[str, Callable[[int], object]], calls: int, warmup: int = 200) -> dict[str, np.ndarray]:
    """Seconds of each call of every case, the cases taking turns call by call.

    :param cases: name -> function of the call index. :param calls: timed calls per case.
    :param warmup: untimed calls per case first.
    """
    for f in cases.values():
        for i in range(warmup):
            f(i)
    out = {name: np.empty(calls) for name in cases}
    clock = time.perf_counter_ns
    for i in range(calls):
        for name, f in cases.items():
            t0 = clock()
            f(i)
            out[name][i] = clock() - t0
    return {name: t * 1e-9 for name, t in out.items()}


def bench_model(name: str, model_zip: Path, trained: bool, folder: Path, calls: int) -> dict:
    """Latencies of one model: predict, each agent's exported actor in both formats, the builder.

    :param name: ``ctde`` or ``sarl``. :param model_zip: the model. :param trained: whether it
    was given (else freshly initialized). :param folder: where to export. :param calls: per case.
    """
    env_id = MODELS[name][0]
    source = load_source(model_zip, env_id=env_id)
    model = source.model
    exports = {fmt: load_export(export(source, fmt, folder / f"{name}_{fmt}").parent, threads=1)[1] for fmt in FORMATS}
    manifest = json.loads((folder / f"{name}_torchscript" / "manifest.json").read_text())
    obs, states = _flight(env_id, model, 256)
    agents = [(a["name"], slice(*a["observation"]["joint_slice"])) for a in manifest["agents"]]
    n = len(obs)
    cases: dict[str, Callable[[int], object]] = {"model.predict (SB3, joint action)": lambda i: model.predict(obs[i % n], deterministic=True)}
    for fmt, label in (("torchscript", "TorchScript"), ("onnx", "ONNX Runtime")):
        for agent, sl in agents:
            run = exports[fmt][agent]
            agent_obs = np.ascontiguousarray(obs[:, sl])
            cases[f"{label} {agent}"] = lambda i, run=run, o=agent_obs: run(o[i % n])
    builder = ObservationBuilder(ObservationConfig.from_dict(manifest["observation"]))
    s0 = states[0]
    builder.reset(s0.x, s0.v, s0.R, s0.W, x_d=np.zeros(3))
    cases["observation builder step (numpy)"] = lambda i: builder.step(states[i % n].x, states[i % n].v, states[i % n].R, states[i % n].W)
    seconds = time_interleaved(cases, calls)
    rows = {case: {"median_us": float(np.median(t) * 1e6), "p90_us": float(np.percentile(t, 90) * 1e6)} for case, t in seconds.items()}
    predict = rows["model.predict (SB3, joint action)"]["median_us"]
    summary = {}
    for label in ("TorchScript", "ONNX Runtime"):
        total = sum(rows[f"{label} {agent}"]["median_us"] for agent, _ in agents)
        summary[label] = {"all_agents_median_us": total, "predict_over_exported": predict / total}
    return {"env": env_id, "agents": [a for a, _ in agents], "model": str(model_zip) if trained else "freshly initialized",
            "rows": rows, "per_step": summary}


def markdown(results: dict) -> str:
    lines = ["| model | case | median µs | p90 µs | predict ÷ case |", "|---|---|---|---|---|"]
    for name, res in results["models"].items():
        predict = res["rows"]["model.predict (SB3, joint action)"]["median_us"]
        for case, row in res["rows"].items():
            lines.append(f"| {name} | {case} | {row['median_us']:.1f} | {row['p90_us']:.1f} | {predict / row['median_us']:.1f} |")
        for label, s in res["per_step"].items():
            lines.append(f"| {name} | {label}, all agents (sum) | {s['all_agents_median_us']:.1f} | | {s['predict_over_exported']:.1f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=None, help="write the results as JSON here")
    parser.add_argument("--calls", type=int, default=5000, help="timed calls per case")
    parser.add_argument("--ctde", type=Path, default=None, help="a trained MATD3 CTDE .zip (default: freshly initialized)")
    parser.add_argument("--sarl", type=Path, default=None, help="a trained CAPS-TD3 SARL .zip (default: freshly initialized)")
    args = parser.parse_args(argv)
    th.set_num_threads(1)  # model.predict and TorchScript; ONNX Runtime is given 1 thread per model too
    import onnxruntime

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        models = {name: bench_model(name, _model_zip(name, getattr(args, name), folder), getattr(args, name) is not None, folder, args.calls)
                  for name in MODELS}
    results = {
        "command": "python " + " ".join([Path(sys.argv[0]).as_posix(), *(argv if argv is not None else sys.argv[1:])]),
        "date": date.today().isoformat(),
        "machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
                    "load_average_1min": os.getloadavg()[0], "python": platform.python_version(), "torch": th.__version__,
                    "onnxruntime": onnxruntime.__version__, "numpy": np.__version__, "sb3_quadmarl": sb3_quadmarl.__version__, "threads": 1},
        "calls_per_case": args.calls,
        "models": models,
    }
    print(markdown(results))
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
