"""train.py fills in the flags left out, whatever else is given; --threads."""

import importlib.util
from pathlib import Path

import pytest

from sb3_quadmarl import zoo

ROOT = Path(__file__).resolve().parent.parent
spec = importlib.util.spec_from_file_location("train_script", ROOT / "train.py")
train = importlib.util.module_from_spec(spec)
spec.loader.exec_module(train)


def _flags(argv: list[str]) -> dict[str, str]:
    """flag -> the value after it (last one wins), for the flags that take one."""
    return {argv[i]: argv[i + 1] for i in range(len(argv) - 1) if argv[i].startswith("-") and not argv[i + 1].startswith("--")}


def test_quickstart_defaults_fill_in_around_given_flags():
    argv = train.prepare(["-n", "3000", "--seed", "4"], interactive=False)
    flags = _flags(argv)
    assert flags["--algo"] == "matd3" and flags["--env"] == "QuadrotorMARL-v0"
    assert flags["--conf-file"].endswith("quickstart.yml") and flags["-tb"] == "runs" and flags["--eval-freq"] == "2000"
    assert flags["-n"] == "3000" and argv.count("--seed") == 1 and flags["--seed"] == "4"
    assert flags["--num-threads"] == "1" and "--threads" not in argv and "--progress" not in argv


def test_algo_and_env_default_from_each_other():
    sarl = _flags(train.prepare(["--env", "QuadrotorSARL-v0"], interactive=False))
    assert sarl["--algo"] == "caps_td3" and sarl["--conf-file"].endswith("quickstart.yml")
    paper = train.prepare(["--algo", "caps_td3", "--threads", "2"])
    flags = _flags(paper)
    assert flags["--env"] == "QuadrotorSARL-v0" and flags["--conf-file"].endswith("caps_td3.yml") and flags["--num-threads"] == "2"
    assert "-tb" not in paper and "--seed" not in paper  # a named algorithm runs the zoo's defaults


def test_progress_bar_only_on_a_terminal():
    assert "--progress" in train.prepare([], interactive=True)
    assert "--progress" not in train.prepare([], interactive=False)


@pytest.mark.parametrize("argv, message", [(["--threads", "0"], "--threads"), (["--threads", "2", "--num-threads", "2"], "not both"),
                                           (["--algo", "ppo"], "unknown algorithm 'ppo'")])
def test_bad_flags_are_refused(argv, message):
    with pytest.raises(zoo.ConfigError, match=message):
        train.prepare(argv)
