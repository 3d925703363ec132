"""The diagnostics in benchmarks/ (steady_state.py's load_run, which hover_hold.py shares): a clear
error on a missing model."""

import importlib.util
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]


def _steady_state():
    spec = importlib.util.spec_from_file_location("steady_state", ROOT / "benchmarks" / "steady_state.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["steady_state"] = module  # its dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("which", ["final_raw", "best_protocol", "best"])
def test_load_run_names_a_missing_model(tmp_path: Path, which: str) -> None:
    steady_state = _steady_state()
    saved = tmp_path / "QuadrotorMARL-v0"
    saved.mkdir()
    (saved / "args.yml").write_text(yaml.safe_dump({"algo": "matd3", "env": "QuadrotorMARL-v0"}))
    (saved / "config.yml").write_text(yaml.safe_dump({"env_kwargs": {"k_x_abs": 3.0}}))
    with pytest.raises(SystemExit, match=f"no {which} model in .*does not exist"):
        steady_state.load_run(tmp_path, which)

