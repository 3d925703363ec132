"""learn() flushes denormals on every torch thread while it runs, and puts each thread's setting back."""

import json
import subprocess
import sys

import pytest
import torch as th

from sb3_quadmarl.common.denormals import flush_denormal_scope, flush_denormal_states, flushes_denormals

# in a fresh process: the flush bits and torch's thread pool belong to the whole process
SCRIPT = r"""
import json
import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from sb3_quadmarl import CAPSTD3
from sb3_quadmarl.common.denormals import flush_denormal_states

th.set_num_threads(2)
x = th.full((1 << 20,), 1e-39)  # large enough for torch to split the product over both threads


class Probe(BaseCallback):
    def __init__(self, fail=False):
        super().__init__()
        self.fail, self.seen = fail, None

    def _on_step(self):
        self.seen = (flush_denormal_states(), int(((x * 0.5) != 0).sum()))
        if self.fail:
            raise RuntimeError("stop")
        return True


def learn(**kwargs):
    probe = Probe(kwargs.pop("fail", False))
    try:
        CAPSTD3("MlpPolicy", "Pendulum-v1", learning_starts=10, batch_size=16, **kwargs).learn(20, callback=probe)
    except RuntimeError:
        pass
    return probe.seen


out = {"before": flush_denormal_states(), "numpy_before": float(np.float64(1e-310) * 1)}
out["inside"] = learn()
out["after"] = flush_denormal_states()
out["numpy_after"] = float(np.float64(1e-310) * 1)
th.set_flush_denormal(True)  # torch's own switch: the calling thread only
out["main_only"] = (flush_denormal_states(), int(((x * 0.5) != 0).sum()))
learn()
out["after_main_only"] = (flush_denormal_states(), int(((x * 0.5) != 0).sum()))
th.set_flush_denormal(False)
out["inside_opted_out"] = learn(flush_denormal=False)
learn(fail=True)
out["after_exception"] = flush_denormal_states()
print(json.dumps(out))
"""


@pytest.fixture(scope="module")
def probe():
    proc = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_learn_flushes_on_every_thread_while_it_runs(probe):
    assert probe["before"] == [False, False]
    states, left = probe["inside"]
    assert states == [True, True] and left == 0


def test_learn_puts_the_host_arithmetic_back(probe):
    assert probe["after"] == [False, False]
    assert probe["numpy_before"] == probe["numpy_after"] == 1e-310  # numpy keeps its denormals


def test_learn_restores_each_thread_as_it_was(probe):
    main_only, left_main_only = probe["main_only"]
    assert main_only == [True, False] and 0 < left_main_only < 1 << 20
    assert probe["after_main_only"] == [main_only, left_main_only]


def test_flush_denormal_false_leaves_it_off_and_an_error_restores_it(probe):
    assert probe["inside_opted_out"][0] == [False, False]
    assert probe["after_exception"] == [False, False]


def test_flush_denormal_scope_in_this_process():
    before = flush_denormal_states()
    with flush_denormal_scope(True):
        assert all(flush_denormal_states()) and (th.tensor([1e-40]) * 0.5).item() == 0.0
        with flush_denormal_scope(False):
            assert not any(flush_denormal_states()) and flushes_denormals() is False
        assert all(flush_denormal_states())
    assert flush_denormal_states() == before
