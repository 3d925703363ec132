#!/usr/bin/env python
"""Train SARL (caps_td3, td3), DTDE and CTDE (matd3) with rl_zoo3's experiment manager.

    python train.py                                   # a few minutes of CTDE, TensorBoard in runs/
    python train.py -n 3000 --seed 2                  # the same quickstart, shorter, another seed
    python train.py --algo matd3 --env QuadrotorMARL-v0 -tb runs --progress            # CTDE, paper recipe
    python train.py --algo matd3 --env QuadrotorMARL-v0 --conf-file zoo_configs/matd3_dtde.yml   # DTDE
    python train.py --algo caps_td3 --env QuadrotorSARL-v0 --seed 1 -n 300000          # SARL
    python train.py --algo matd3 --env QuadrotorMARL-v0 -i logs/matd3/QuadrotorMARL-v0_1/QuadrotorMARL-v0.zip

Every rl_zoo3 flag works (-n, --seed, -tb, --eval-freq, --eval-episodes, --save-freq, -f, -i,
--save-replay-buffer, --progress, -params, --optimize, ...); runs go to logs/<algo>/<env>_<id>/.
``--threads N`` sets torch's thread count (the zoo's --num-threads). Flags left out are filled in:
--algo matd3 (caps_td3 with --env QuadrotorSARL-v0), --env by the algorithm, and the config file
zoo_configs/<algo>.yml, or without --algo the quickstart: zoo_configs/quickstart.yml with
-tb runs, --eval-freq 2000, --eval-episodes 3, --seed 0, --threads 1 (and --progress on a
terminal), each where not given. The config is checked before anything runs (and -i refuses an
actor-only save: it has no critics to train on), and a run that fails before saving a model leaves
no folder behind.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace
from pathlib import Path

from sb3_quadmarl import validation, zoo
from sb3_quadmarl.common.actor_only import SavedWithoutCritics, check_trainable_file
from sb3_quadmarl.envs.config import evaluation_env_kwargs
from sb3_quadmarl.resume import checkpoint_info

zoo.register()  # our algorithms, config names and experiment hooks in rl_zoo3

# what a run without --algo gets for each flag it leaves out (the quickstart); -P/--progress is
# added too when a terminal shows it
QUICKSTART_FLAGS = {"tensorboard_log": ("-tb", "runs"), "eval_freq": ("--eval-freq", "2000"),
                    "eval_episodes": ("--eval-episodes", "3"), "seed": ("--seed", "0"), "threads": ("--threads", "1")}
OUR_HELP = """train.py adds to the zoo's flags below:
  --threads N        torch threads (the zoo's --num-threads); on 2 busy cores 1 is fastest
Flags left out are filled in: --algo matd3 (caps_td3 for --env QuadrotorSARL-v0), --env by the
algorithm, --conf-file zoo_configs/<algo>.yml, or zoo_configs/quickstart.yml without --algo;
without --algo also -tb runs, --eval-freq 2000, --eval-episodes 3, --seed 0, --threads 1.
"""


def _peek(argv: list[str]) -> argparse.Namespace:
    """The flags this wrapper reads before handing over to the zoo; ``None`` where not given.

    :param argv: command-line arguments, without the program name.
    """
    parser = argparse.ArgumentParser(add_help=False)
    parser.add_argument("--algo", default=None)
    parser.add_argument("--env", default=None)
    parser.add_argument("-conf", "--conf-file", default=None)
    parser.add_argument("-params", "--hyperparams", nargs="+", action=zoo.CheckedStoreDict, default=None)
    parser.add_argument("-f", "--log-folder", default="logs")
    parser.add_argument("-i", "--trained-agent", default="")
    parser.add_argument("-n", "--n-timesteps", default=None)  # a string: the zoo's parser names a non-integer
    parser.add_argument("--env-kwargs", nargs="+", action=zoo.CheckedStoreDict, default=None)
    parser.add_argument("--eval-env-kwargs", nargs="+", default=None)
    parser.add_argument("-tb", "--tensorboard-log", default=None)
    parser.add_argument("--eval-freq", default=None)
    parser.add_argument("--eval-episodes", default=None)
    parser.add_argument("--seed", default=None)
    parser.add_argument("-P", "--progress", action="store_true")
    parser.add_argument("--threads", default=None)
    parser.add_argument("--num-threads", default=None)
    parser.add_argument("-h", "--help", action="store_true")
    return parser.parse_known_args(argv)[0]


def _threads_to_zoo(argv: list[str], threads: str) -> list[str]:
    """Replace ``--threads N`` (or ``--threads=N``) by the zoo's ``--num-threads N``.

    :param argv: command-line arguments, without the program name.
    :param threads: the value given to ``--threads``.
    """
    if not threads.isdigit() or int(threads) < 1:
        raise zoo.ConfigError(f"--threads must be an integer >= 1, got {threads!r}")
    out, skip = [], False
    for i, arg in enumerate(argv):
        if skip:
            skip = False
        elif arg == "--threads":
            skip = True
        elif not arg.startswith("--threads="):
            out.append(arg)
    return [*out, "--num-threads", threads]


def prepare(argv: list[str], interactive: bool | None = None) -> list[str]:
    """Fill in the flags left out and check the hyperparameters; returns the zoo's argv.

    :param argv: command-line arguments, without the program name.
    :param interactive: whether a terminal shows the progress bar (default: stderr is a tty).
    """
    argv = list(argv)
    given = _peek(argv)
    if given.help:
        return argv
    if given.algo is not None and given.algo not in zoo.CLI_ALGOS:
        raise zoo.ConfigError(f"unknown algorithm {given.algo!r}; choose one of {list(zoo.CLI_ALGOS)}")
    quickstart = given.algo is None
    algo = given.algo or zoo.DEFAULT_ALGO.get(given.env, "matd3")
    env_id = given.env or zoo.DEFAULT_ENV[algo]
    argv += [] if given.algo else ["--algo", algo]
    argv += [] if given.env else ["--env", env_id]
    if quickstart:
        for name, (flag, value) in QUICKSTART_FLAGS.items():
            if getattr(given, name) is None and not (name == "threads" and given.num_threads is not None):
                argv += [flag, value]
        if not given.progress and (sys.stderr.isatty() if interactive is None else interactive):
            argv.append("--progress")
    threads = _peek(argv).threads
    if threads is not None:
        if given.num_threads is not None:
            raise zoo.ConfigError("give --threads or --num-threads, not both")
        argv = _threads_to_zoo(argv, threads)
    conf_file = given.conf_file
    if conf_file is None:
        conf_file = str(zoo.CONFIG_DIR / ("quickstart.yml" if quickstart else f"{algo}.yml"))
        argv += ["--conf-file", conf_file]
    if given.trained_agent and Path(given.trained_agent).is_file():  # a warm start needs trained critics to go on from
        try:
            check_trainable_file(given.trained_agent, "-i (a warm start)")
        except SavedWithoutCritics as exc:
            raise zoo.ConfigError(str(exc)) from exc
    if given.n_timesteps is not None and given.n_timesteps.lstrip("-").isdigit():
        # the zoo reads -n <= 0 as "the config's budget": refuse it rather than train that
        try:
            validation.check("hyperparameter", "n_timesteps", int(given.n_timesteps), label="-n/--n-timesteps")
        except ValueError as exc:
            raise zoo.ConfigError(str(exc)) from exc
    hyperparams = zoo.load_config(Path(conf_file), env_id)
    hyperparams.update(given.hyperparams or {})
    where = f"{conf_file} [{env_id}]"
    zoo.check_hyperparams(algo, hyperparams, where)
    env_kwargs = given.env_kwargs if given.env_kwargs is not None else hyperparams.get("env_kwargs") or {}  # the zoo's precedence
    zoo.check_env_kwargs(env_id, env_kwargs, where)
    if given.eval_env_kwargs is None:  # evaluate in the training env's options, on the nominal vehicle
        eval_kwargs = evaluation_env_kwargs(env_kwargs)  # and the registered length
        argv += ["--eval-env-kwargs", *(f"{k}:{v!r}" for k, v in eval_kwargs.items())]
    return argv


def _run_control(argv: list[str]) -> tuple[list[str], zoo.TrainingControl]:
    """Take ``--resume RUN`` and ``--checkpoint-freq N`` out of ``argv``; with ``--resume``, the
    argv is the run's own (kept in ``<run>/<env>/train_argv.json``).

    :param argv: command-line arguments, without the program name.
    """
    parser = argparse.ArgumentParser(add_help=False)
    parser.add_argument("--resume", type=Path, default=None)
    parser.add_argument("--checkpoint-freq", default=None)
    ours, rest = parser.parse_known_args(argv)
    control = zoo.TrainingControl()
    if ours.checkpoint_freq is not None:
        if not ours.checkpoint_freq.isdigit():
            raise zoo.ConfigError(f"--checkpoint-freq must be an integer >= 0, got {ours.checkpoint_freq!r}")
        control.checkpoint.save_freq = int(ours.checkpoint_freq)
    if ours.resume is None:
        return rest, control
    if rest:
        raise zoo.ConfigError(f"--resume continues the run with its own flags; leave out {rest}")
    commands = sorted(ours.resume.glob(f"*/{zoo.COMMAND_FILE}"))
    if not ours.resume.is_dir() or not commands:
        raise zoo.ConfigError(f"--resume {ours.resume}: not a run folder made by train.py (no */{zoo.COMMAND_FILE})")
    info = checkpoint_info(ours.resume)
    if info is None:
        raise zoo.ConfigError(f"--resume {ours.resume}: the run has no checkpoint (it finished, or stopped before its first one)")
    control.resume_from = ours.resume.resolve()
    print(f"resuming {ours.resume} at step {info['num_timesteps']}")
    return json.loads(commands[0].read_text()), control


def _mark_failed(run: Path, exc: BaseException) -> None:
    """Keep a failed run's folder, with ``FAILED`` saying why (nothing it made is deleted)."""
    (run / "FAILED").write_text(f"{time.strftime('%Y-%m-%d %H:%M:%S')}: {type(exc).__name__}: {exc}\n")
    print(f"train.py: the run failed; its folder {run} is kept (see {run / 'FAILED'})", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """Train with the zoo; returns the exit status (2 for a config or flag that cannot train, 130
    for a run stopped by Ctrl-C at a checkpoint: ``--resume`` continues it).

    :param argv: command-line arguments, without the program name (default: ``sys.argv[1:]``).
    """
    try:
        argv, control = _run_control(sys.argv[1:] if argv is None else argv)
        if control.resume_from is None:
            argv = prepare(argv)
    except zoo.ConfigError as exc:
        print(f"train.py: error: {exc}", file=sys.stderr)
        return 2
    args = _peek(argv)
    sys.argv = [sys.argv[0], *argv]
    import rl_zoo3.train

    if args.help:
        print(OUR_HELP)
        rl_zoo3.train.train()  # prints the zoo's flags and exits
    algo_dir = Path(args.log_folder) / args.algo
    before = set(algo_dir.glob("*")) if algo_dir.exists() else set()
    zoo.CONTROL, zoo.LAST_EXPERIMENT = replace(control, argv=argv), None
    try:
        rl_zoo3.train.train()
    except Exception as exc:
        runs = [control.resume_from] if control.resume_from else [r for r in set(algo_dir.glob("*")) - before if r.is_dir()]
        for run in runs:
            _mark_failed(run, exc)
        raise
    finally:
        zoo.CONTROL = zoo.TrainingControl()
    exp = zoo.LAST_EXPERIMENT
    if exp is not None and exp.interrupted is not None:
        print(f"train.py: stopped at step {getattr(exp.interrupted, 'step', '?')}; continue with: python train.py --resume {exp.save_path}")
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
