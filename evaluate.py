#!/usr/bin/env python
"""Fly a trained model (or a classical baseline) through the evaluation protocol.

    python evaluate.py                                            # geometric controller, SARL env
    python evaluate.py --algo matd3 --env QuadrotorMARL-v0        # latest run in logs/matd3/
    python evaluate.py --algo matd3 --env QuadrotorMARL-v0 --exp-id 2 --load-best --physics pybullet
    python evaluate.py --model path/to/model.zip --algo caps_td3 --env QuadrotorSARL-v0 --plot traj.png
    python evaluate.py --baseline geometric --env QuadrotorMARL-v0 --yaw0 30 150 --n-starts 100 --json out.json
    python evaluate.py --export deploy/ctde --physics pybullet    # an export folder of python -m sb3_quadmarl.export
    python evaluate.py --algo matd3 --env QuadrotorMARL-v0 --goal-x 2 -1 -0.5 --goal-heading-deg 90   # elsewhere

Prints the paper-style table (mean e_x [cm], mean e_b1 [deg], crashes, smoothness) per initial
heading error, writes it as JSON with --json, and with --plot the e_x(t), e_b1(t), tilt(t)
figure of start --plot-start. --goal-x and --goal-heading-deg move and turn the whole protocol
(goal, start cube and initial headings). --export flies the exported actors (ONNX or TorchScript)
in the env and with the env options their manifest names. A model whose class or spaces do not match --algo and
--env (with --env-kwargs) is refused with the reason, as are a file that is not a complete model
.zip, flags out of their range (sb3_quadmarl/validation.py: --duration 0, --yaw0 nan) and --json
or --plot paths that cannot be written, all before anything flies.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import gymnasium as gym
from rl_zoo3.utils import StoreDict

import rl_zoo3
from stable_baselines3.common.save_util import load_from_zip_file

from sb3_quadmarl import validation, zoo
from sb3_quadmarl.common.model_files import saved_algorithm, saved_policy_class
from sb3_quadmarl.controllers import GeometricController
from sb3_quadmarl.deploy import ExportedPolicy
from sb3_quadmarl.evaluation import ProtocolConfig, format_table, run_protocol
from sb3_quadmarl.evaluation.protocol import protocol_steps
from sb3_quadmarl.plots import run_dirs, trajectory_figure

zoo.register()  # rl_zoo3.ALGOS with matd3 and caps_td3

TASK_OF_ENV = zoo.TASK_OF_ENV
BASELINES = {"geometric": GeometricController}


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", choices=sorted(TASK_OF_ENV), default=None, help="env the policy acts in (default: the export's, else QuadrotorSARL-v0)")
    parser.add_argument("--algo", choices=zoo.CLI_ALGOS, default=None, help="algorithm of the model to load")
    parser.add_argument("--model", type=Path, default=None, help="model .zip (default: from the zoo layout)")
    parser.add_argument("-f", "--log-folder", type=Path, default=Path("logs"), help="zoo log folder")
    parser.add_argument("--exp-id", type=int, default=0, help="run id in the zoo layout (0: latest)")
    parser.add_argument("--load-best", action="store_true", help="load best_model.zip instead of the final model")
    parser.add_argument("--baseline", choices=sorted(BASELINES), default=None, help="evaluate a classical controller instead")
    parser.add_argument("--export", type=Path, default=None, help="evaluate an export folder (python -m sb3_quadmarl.export) instead")
    parser.add_argument("--physics", choices=["ode", "pybullet"], default="ode", help="physics backend")
    parser.add_argument("--preset", choices=["realistic", "matched"], default="realistic", help="PyBullet gap preset (with --physics pybullet)")
    parser.add_argument("--env-kwargs", nargs="+", action=StoreDict, default={},
                        help="env options the model was trained with, k:v (as rl_zoo3); with --export, over its manifest's")
    parser.add_argument("--yaw0", type=float, nargs="+", default=[30.0, 150.0], help="initial heading errors [deg]")
    parser.add_argument("--n-starts", type=int, default=100, help="starts per initial heading error")
    parser.add_argument("--duration", type=float, default=7.0, help="episode length [s]")
    parser.add_argument("--seed", type=int, default=0, help="seed of the starts (and of PyBullet's sensor noise)")
    parser.add_argument("--goal-x", type=float, nargs=3, default=[0.0, 0.0, 0.0], metavar=("X1", "X2", "X3"),
                        help="goal position x_d [m], paper frame (e3 down); the starts are around it")
    parser.add_argument("--goal-heading-deg", type=float, default=0.0, help="commanded heading b1d, about e3 from e1 [deg]")
    parser.add_argument("--json", type=Path, default=None, help="write the rows to this JSON file")
    parser.add_argument("--plot", type=Path, default=None, help="write the e_x(t), e_R(t) figure to this PNG")
    parser.add_argument("--plot-start", type=int, default=0, help="start whose trajectory --plot shows")
    parser.add_argument("--overwrite", action="store_true", help="allow --json/--plot to replace existing files")
    args = parser.parse_args(argv)
    if args.model is not None and args.algo is None:
        parser.error("--model needs --algo (the class to load it with)")
    if args.baseline is not None and (args.algo or args.model):
        parser.error("give either --baseline or a model (--algo/--model), not both")
    if args.export is not None and (args.baseline or args.algo or args.model):
        parser.error("--export flies the export alone: leave out --baseline, --algo and --model")
    if args.baseline is None and args.algo is None and args.export is None:
        args.baseline = "geometric"
    if args.env is None and args.export is None:
        args.env = "QuadrotorSARL-v0"
    for flag, key, value in (("--n-starts", "n_starts", args.n_starts), ("--yaw0", "yaw0_deg", args.yaw0),
                             ("--duration", "duration_s", args.duration), ("--seed", "seed", args.seed),
                             ("--goal-x", "goal_x", args.goal_x), ("--goal-heading-deg", "goal_heading_deg", args.goal_heading_deg)):
        try:  # the protocol's ranges: sb3_quadmarl/validation.py, section "protocol"
            validation.check("protocol", key, value, label=flag)
        except ValueError as exc:
            parser.error(str(exc))
    if not 0 <= args.plot_start < args.n_starts:
        parser.error(f"--plot-start must be in [0, {args.n_starts}), got {args.plot_start}")
    for flag, out in (("--json", args.json), ("--plot", args.plot)):
        if out is not None:  # before the protocol runs, not after it
            problem = output_problem(out, args.overwrite)
            if problem:
                parser.error(f"{flag} {out}: {problem}")
    return args


def output_problem(path: Path, overwrite: bool) -> str | None:
    """Why ``path`` cannot be written (a folder, an existing file without ``overwrite``, a parent
    that is a file or not writable), or ``None`` when it can.

    :param path: the output file. :param overwrite: whether an existing file may be replaced.
    """
    if path.is_dir():
        return "is a directory; give a file name"
    if path.exists():
        if not overwrite:
            return "exists; pass --overwrite to replace it"
        return None if os.access(path, os.W_OK) else "exists and is not writable"
    parent = path.parent
    while not parent.exists():  # the folders still to make are made later, under the nearest existing one
        parent = parent.parent
    if not parent.is_dir():
        return f"cannot be created: {parent} is a file, not a folder"
    if not os.access(parent, os.W_OK | os.X_OK):
        return f"cannot be created: {parent} is not writable"
    return None


def model_path(args: argparse.Namespace) -> Path:
    """The .zip to load: --model, or the zoo layout logs/<algo>/<env>_<id>/."""
    if args.model is not None:
        path = args.model
    else:
        runs = run_dirs(args.log_folder, args.algo, args.env)
        if not runs:
            raise FileNotFoundError(f"no runs of {args.algo} on {args.env} under {args.log_folder / args.algo}")
        by_id = {int(r.name.rsplit("_", 1)[1]): r for r in runs}
        exp_id = max(by_id) if args.exp_id == 0 else args.exp_id
        if exp_id not in by_id:
            raise FileNotFoundError(f"no run {args.env}_{exp_id} under {args.log_folder / args.algo}; have ids {sorted(by_id)}")
        path = by_id[exp_id] / ("best_model.zip" if args.load_best else f"{args.env}.zip")
    if not path.exists():
        raise FileNotFoundError(f"model file {path} does not exist")
    if path.is_dir():
        raise ValueError(f"--model {path} is a directory; give the model .zip (e.g. {path}/{args.env}.zip or {path}/best_model.zip)")
    return path


def load_export_settings(args: argparse.Namespace) -> ExportedPolicy:
    """The export at --export; sets --env to its env and lays --env-kwargs over its manifest's env
    options. ``ValueError`` (``ExportError``) for a folder that is no export or an --env it contradicts.

    :param args: the parsed flags (``env`` and ``env_kwargs`` are filled in).
    """
    policy = ExportedPolicy(args.export)
    manifest = policy.manifest
    env_id, task = manifest.get("source", {}).get("env_id"), manifest.get("task")
    if TASK_OF_ENV.get(env_id) != task:
        raise ValueError(f"export {args.export} was made for env {env_id!r} (task {task!r}); evaluate.py flies {sorted(TASK_OF_ENV)}")
    if args.env is not None and args.env != env_id:
        raise ValueError(f"--env {args.env} contradicts export {args.export}, made for {env_id}; leave --env out")
    saved = manifest.get("env_config", {}).get("env_kwargs") or {}
    args.env = env_id
    args.env_kwargs = {**{k: v for k, v in saved.items() if k not in ("physics", "physics_kwargs")}, **args.env_kwargs}
    return policy


def load_policy(args: argparse.Namespace, env: gym.Env, exported: ExportedPolicy | None = None):
    """The policy to fly and its name: the export, the baseline, or the model checked against --algo and the env.

    :param args: the parsed flags. :param env: the env built from --env and --env-kwargs.
    :param exported: the loaded --export, checked against the env's agents.
    """
    if exported is not None:
        mine = [(a.name, a.obs_slice, a.action_slice) for a in env.unwrapped.agents]
        if exported.agent_slices != mine:
            raise ValueError(f"export {args.export} has agents (name, observation slice, action slice) {exported.agent_slices}, "
                             f"but {args.env} with these options has {mine}")
        return exported, f"{exported.manifest['source']['algo']} {exported.manifest['format']} export"
    if args.baseline is not None:
        return BASELINES[args.baseline](env), args.baseline
    path = model_path(args)
    check_model_matches(path, args.algo, args.env, env)
    return rl_zoo3.ALGOS[args.algo].load(path, device="cpu"), args.algo


def algo_of_model(path: Path) -> str | None:
    """The zoo algorithm whose policy class saved the model at ``path`` (the most specific
    match), or ``None`` for a policy none of them uses; ``ValueError`` for a file that is not
    a complete model .zip (a folder, truncated, corrupt).

    :param path: a model .zip saved by SB3.
    """
    return saved_algorithm(saved_policy_class(path), {name: rl_zoo3.ALGOS[name] for name in zoo.CLI_ALGOS})


def check_model_matches(path: Path, algo: str, env_id: str, env: gym.Env) -> None:
    """Raise ``ValueError`` naming the mismatch when the model at ``path`` was not saved by
    ``algo`` or does not fit ``env``'s observation and action spaces.

    :param path: a model .zip. :param algo: the --algo given. :param env_id: the --env given.
    :param env: the env built from --env and --env-kwargs.
    """
    saved_by = algo_of_model(path)
    if saved_by != algo:
        hint = f"; pass --algo {saved_by}" if saved_by else ""
        raise ValueError(f"model {path} was saved by {saved_by or 'another algorithm'} (policy {saved_policy_class(path).__name__}), not {algo}{hint}")
    data, _, _ = load_from_zip_file(path, load_data=True, print_system_info=False)
    for what in ("observation_space", "action_space"):
        mine, theirs = data[what], getattr(env, what)
        if mine != theirs:
            raise ValueError(f"model {path} was trained with {what} {mine}, but {env_id} (these options) has {theirs}; "
                             "give --env the env it was trained on, and --env-kwargs the options it was trained with")


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        exported = load_export_settings(args) if args.export is not None else None
        env_kwargs: dict = {**args.env_kwargs, "physics": args.physics}
        if args.physics == "pybullet":  # run_protocol seeds the sensor noise with --seed
            env_kwargs["physics_kwargs"] = {"preset": args.preset}
        config = ProtocolConfig(n_starts=args.n_starts, yaw0_deg=tuple(args.yaw0), duration_s=args.duration, seed=args.seed,
                                goal_x=tuple(args.goal_x), goal_heading_deg=args.goal_heading_deg)
        env = gym.make(args.env, **env_kwargs)
        protocol_steps(config, env.unwrapped.config.dt)  # --duration of at least one control step
        policy, name = load_policy(args, env, exported)
    except (FileNotFoundError, TypeError, ValueError) as exc:
        print(f"evaluate.py: error: {exc}", file=sys.stderr)
        return 2
    rows = run_protocol(policy, TASK_OF_ENV[args.env], config, env_kwargs=env_kwargs, record_start=args.plot_start if args.plot else None)
    physics = args.physics if args.physics == "ode" else f"pybullet {args.preset}"
    print(format_table(rows, f"{name} ({args.env}, {physics})"))
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        record = {"method": name, "model": None if args.baseline else str(args.export or model_path(args)), "env": args.env,
                  "physics": physics, "goal_x": list(args.goal_x), "goal_heading_deg": args.goal_heading_deg,
                  "rows": [r.to_dict() for r in rows]}
        args.json.write_text(json.dumps(record, indent=2))
    if args.plot is not None:
        trajectories = {f"psi0 = {r.yaw0_deg:.0f} deg": r.trajectory for r in rows}
        trajectory_figure(trajectories, args.plot, f"{name} on {args.env}, {physics}: start {args.plot_start} of the protocol")
    return 0


if __name__ == "__main__":
    sys.exit(main())
