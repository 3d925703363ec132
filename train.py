#!/usr/bin/env python
"""Train SARL (caps_td3, td3), DTDE and CTDE (matd3) with rl_zoo3's experiment manager.

    python train.py                                   # a few minutes of CTDE, TensorBoard in runs/
    python train.py --algo matd3 --env QuadrotorMARL-v0 -tb runs --progress            # CTDE, paper recipe
    python train.py --algo matd3 --env QuadrotorMARL-v0 --conf-file zoo_configs/matd3_dtde.yml   # DTDE
    python train.py --algo caps_td3 --env QuadrotorSARL-v0 --seed 1 -n 300000          # SARL
    python train.py --algo matd3 --env QuadrotorMARL-v0 -i logs/matd3/QuadrotorMARL-v0_1/QuadrotorMARL-v0.zip

Every rl_zoo3 flag works (-n, --seed, -tb, --eval-freq, --eval-episodes, --save-freq, -f, -i,
--save-replay-buffer, --progress, -params, --optimize, ...); runs go to logs/<algo>/<env>_<id>/.
Without --conf-file the file is zoo_configs/<algo>.yml. The config is checked before anything
runs, and a run that fails before saving a model leaves no folder behind.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

from rl_zoo3.utils import StoreDict

from sb3_quadmarl import zoo

QUICKSTART = [
    "--algo", "matd3", "--env", "QuadrotorMARL-v0", "--conf-file", str(zoo.CONFIG_DIR / "quickstart.yml"),
    "-tb", "runs", "--eval-freq", "2000", "--eval-episodes", "3", "--seed", "0", "--progress",
]


def _peek(argv: list[str]) -> argparse.Namespace:
    """The flags this wrapper needs to read before handing over to the zoo."""
    parser = argparse.ArgumentParser(add_help=False)
    parser.add_argument("--algo", default="ppo")
    parser.add_argument("--env", default="CartPole-v1")
    parser.add_argument("-conf", "--conf-file", default=None)
    parser.add_argument("-params", "--hyperparams", nargs="+", action=StoreDict, default=None)
    parser.add_argument("-f", "--log-folder", default="logs")
    parser.add_argument("--env-kwargs", nargs="+", action=StoreDict, default=None)
    parser.add_argument("--eval-env-kwargs", nargs="+", default=None)
    parser.add_argument("-h", "--help", action="store_true")
    return parser.parse_known_args(argv)[0]


def prepare(argv: list[str]) -> list[str]:
    """Fill in our defaults and check the hyperparameters; returns the zoo's argv."""
    argv = list(argv) if argv else list(QUICKSTART)
    args = _peek(argv)
    if args.help:
        return argv
    if args.algo not in zoo.CLI_ALGOS:
        raise zoo.ConfigError(f"unknown algorithm {args.algo!r}; choose one of {list(zoo.CLI_ALGOS)}")
    if args.conf_file is None:
        args.conf_file = str(zoo.CONFIG_DIR / f"{args.algo}.yml")
        argv += ["--conf-file", args.conf_file]
    hyperparams = zoo.load_config(Path(args.conf_file), args.env)
    hyperparams.update(args.hyperparams or {})
    where = f"{args.conf_file} [{args.env}]"
    zoo.check_hyperparams(args.algo, hyperparams, where)
    env_kwargs = args.env_kwargs if args.env_kwargs is not None else hyperparams.get("env_kwargs") or {}  # the zoo's precedence
    zoo.check_env_kwargs(args.env, env_kwargs, where)
    if args.eval_env_kwargs is None:  # evaluate in the training env's options, on the nominal vehicle
        eval_kwargs = {**env_kwargs, "domain_randomization": False}
        argv += ["--eval-env-kwargs", *(f"{k}:{v!r}" for k, v in eval_kwargs.items())]
    return argv


def main(argv: list[str] | None = None) -> int:
    zoo.register()
    try:
        argv = prepare(sys.argv[1:] if argv is None else argv)
    except zoo.ConfigError as exc:
        print(f"train.py: error: {exc}", file=sys.stderr)
        return 2
    args = _peek(argv)
    algo_dir = Path(args.log_folder) / args.algo
    before = set(algo_dir.glob("*")) if algo_dir.exists() else set()
    sys.argv = [sys.argv[0], *argv]
    import rl_zoo3.train

    try:
        rl_zoo3.train.train()
    except BaseException:
        for run in set(algo_dir.glob("*")) - before:  # a run that never saved a model
            if run.is_dir() and not any(run.rglob("*.zip")):
                shutil.rmtree(run)
        raise
    return 0


if __name__ == "__main__":
    sys.exit(main())
