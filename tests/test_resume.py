"""Exact resume: a run stopped by Ctrl-C and resumed with ``train.py --resume`` gives the bytes of
one that never stopped (seeded, ODE env, one torch thread)."""

from __future__ import annotations

import os
import signal
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

import train
from sb3_quadmarl.matd3 import MATD3
from sb3_quadmarl.resume import CHECKPOINT, checkpoint_info

pytestmark = pytest.mark.slow  # trains models or runs the CLIs end to end

STEPS, STOP = 700, 437  # the stop falls mid-episode, between evaluations and after learning starts
RUN = Path("logs") / "matd3" / "QuadrotorMARL-v0_1"


class SigintAtStep(BaseCallback):
    """Send this process a real SIGINT (a Ctrl-C) when the step count reaches ``step``."""

    def __init__(self, step: int = -1) -> None:
        super().__init__()
        self.step = step

    def _on_step(self) -> bool:
        if self.num_timesteps == self.step:
            os.kill(os.getpid(), signal.SIGINT)
        return True


def _argv(folder: Path, sigint_at: int) -> list[str]:
    callbacks = (f"callback:[{{'test_resume.SigintAtStep':{{'step':{sigint_at}}}}},"
                 "{'sb3_quadmarl.callbacks.ProtocolEvalCallback':{'eval_freq':300,'n_starts':1,'duration_s':1.0}}]")
    return ["--algo", "matd3", "--env", "QuadrotorMARL-v0", "-n", str(STEPS), "--seed", "3", "--threads", "1",
            "-f", str(folder / "logs"), "-tb", str(folder / "tb"), "--eval-freq", "250", "--eval-episodes", "1",
            "--save-replay-buffer", "--checkpoint-freq", "200",
            "-params", "learning_starts:100", "batch_size:32", "policy_delay:2", "buffer_size:2000",
            "policy_kwargs:dict(critic_net_arch=[32,32])", "n_steps:3", "mirror_batch:0.5", callbacks]  # n-step windows and the mirror draws resume too


def _train(folder: Path, argv: list[str]) -> int:
    cwd = os.getcwd()
    os.chdir(folder)
    try:
        return train.main(argv)
    finally:
        os.chdir(cwd)


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> tuple[Path, Path, int, dict]:
    """An uninterrupted run, and the same run Ctrl-C'd at step STOP then resumed."""
    whole, parts = tmp_path_factory.mktemp("whole"), tmp_path_factory.mktemp("parts")
    assert _train(whole, _argv(whole, -1)) == 0
    code = _train(parts, _argv(parts, STOP))
    info = checkpoint_info(parts / RUN)
    assert _train(parts, ["--resume", str(parts / RUN)]) == 0
    return whole / RUN, parts / RUN, code, info


def _zip_tensors(path: Path) -> dict[str, th.Tensor]:
    out = {}
    with zipfile.ZipFile(path) as archive:
        for name in archive.namelist():
            if name.endswith(".pth"):
                with archive.open(name) as handle:
                    state = th.load(handle, map_location="cpu", weights_only=False)
                for key, value in _flatten(state, name):
                    out[key] = value
    return out


def _flatten(obj, prefix: str):
    if isinstance(obj, th.Tensor):
        yield prefix, obj
    elif isinstance(obj, dict):
        for key, value in obj.items():
            yield from _flatten(value, f"{prefix}/{key}")
    elif isinstance(obj, (list, tuple)):
        for i, value in enumerate(obj):
            yield from _flatten(value, f"{prefix}/{i}")


def test_ctrl_c_checkpoints_at_the_step_and_says_how_to_go_on(runs) -> None:
    _, parts, code, info = runs
    assert code == 130
    assert info["num_timesteps"] == STOP and info["reason"] == "Ctrl-C"
    assert not (parts / CHECKPOINT).exists()  # the finished run's final model supersedes it


def test_resumed_run_is_bit_identical_to_an_uninterrupted_one(runs) -> None:
    whole, parts, _, _ = runs
    a, b = _zip_tensors(whole / "QuadrotorMARL-v0.zip"), _zip_tensors(parts / "QuadrotorMARL-v0.zip")
    assert a.keys() == b.keys() and any("optimizer" in k for k in a)  # weights and both optimizers' moments
    for key in a:
        assert th.equal(a[key], b[key]), key
    ma, mb = MATD3.load(whole / "QuadrotorMARL-v0.zip"), MATD3.load(parts / "QuadrotorMARL-v0.zip")
    assert ma.num_timesteps == mb.num_timesteps == STEPS and ma._n_updates == mb._n_updates
    ma.load_replay_buffer(whole / "replay_buffer.pkl")
    mb.load_replay_buffer(parts / "replay_buffer.pkl")
    assert ma.replay_buffer.pos == mb.replay_buffer.pos == STEPS
    for field in ("observations", "actions", "rewards", "next_observations", "dones"):
        fa, fb = getattr(ma.replay_buffer, field), getattr(mb.replay_buffer, field)
        for xa, xb in zip(*(x.values() if isinstance(x, dict) else [x] for x in (fa, fb))):
            assert np.array_equal(xa, xb), field


def test_logs_continue_where_they_stopped(runs) -> None:
    """monitor.csv keeps every episode once, the eval curve is whole, and TensorBoard goes on in
    the same run folder past the stop."""
    whole, parts, _, _ = runs
    rows = [np.genfromtxt(run / "0.monitor.csv", delimiter=",", skip_header=2, usecols=(0, 1)) for run in (whole, parts)]
    assert len(rows[0]) > 3 and np.array_equal(rows[0], rows[1])
    ev = [np.load(run / "evaluations.npz") for run in (whole, parts)]
    assert np.array_equal(ev[0]["timesteps"], [250, 500]) and np.array_equal(ev[1]["timesteps"], ev[0]["timesteps"])
    assert np.array_equal(ev[0]["results"], ev[1]["results"])
    tb = parts.parent.parent.parent / "tb" / "QuadrotorMARL-v0"
    assert [p.name for p in tb.iterdir()] == ["MATD3_1"]
    acc = EventAccumulator(str(tb / "MATD3_1"))
    acc.Reload()
    steps = [e.step for e in acc.Scalars("eval/ex_cm_30deg")]
    assert steps == [300, 600]  # one before the stop, one after it


def test_resume_refuses_what_it_cannot_continue(tmp_path: Path, runs) -> None:
    _, parts, _, _ = runs
    assert train.main(["--resume", str(tmp_path)]) == 2  # not a run folder
    assert train.main(["--resume", str(parts)]) == 2  # finished: no checkpoint
    assert train.main(["--resume", str(parts), "-n", "5"]) == 2  # the run's own flags only


class FailAtStep(BaseCallback):
    """Raise at ``step``: a run that dies late, after its folder exists."""

    def __init__(self, step: int = 60) -> None:
        super().__init__()
        self.step = step

    def _on_step(self) -> bool:
        if self.num_timesteps == self.step:
            raise RuntimeError("the run dies here")
        return True


class BlockFinalSave(BaseCallback):
    """At the end of training, move the run folder away and leave a file in its place: the final
    save into it fails."""

    def _on_step(self) -> bool:
        return True

    def _on_training_end(self) -> None:
        run = Path(self.model.logger.get_dir()).parents[2] / RUN
        if run.is_dir():  # called twice: by SB3 and by the zoo
            run.rename(run.with_name("moved"))
            run.write_text("not a folder")


def _tiny(folder: Path, callback: str) -> list[str]:
    return ["--algo", "matd3", "--env", "QuadrotorMARL-v0", "-n", "120", "--seed", "0", "--threads", "1", "-f", str(folder / "logs"),
            "-tb", str(folder / "tb"), "--eval-freq", "0", "-params", "learning_starts:50", "batch_size:16",
            "policy_kwargs:dict(critic_net_arch=[16,16])", f"callback:[{{'{callback}':{{}}}}]"]


def test_a_run_that_fails_keeps_its_folder_marked_failed(tmp_path: Path) -> None:
    with pytest.raises(RuntimeError, match="the run dies here"):
        _train(tmp_path, _tiny(tmp_path, "test_resume.FailAtStep"))
    run = tmp_path / RUN
    assert (run / "0.monitor.csv").exists() and (run / "QuadrotorMARL-v0" / "config.yml").exists()
    assert "RuntimeError: the run dies here" in (run / "FAILED").read_text()


def test_a_final_save_that_fails_goes_to_a_fallback_it_names(tmp_path: Path, capsys) -> None:
    assert _train(tmp_path, _tiny(tmp_path, "test_resume.BlockFinalSave")) == 0
    out = capsys.readouterr().out
    assert "could not save the model to" in out
    fallback = Path(out.split("saved it to ")[1].split(" instead")[0])
    model = MATD3.load(fallback / "QuadrotorMARL-v0.zip")
    assert model.num_timesteps == 120
