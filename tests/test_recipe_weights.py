"""The shipped recipes train the same weights as the package did when they were published.

Each recipe's zoo config trains a short seeded run through train.py (500 env steps, updates from
step 200: 300 critic and 100 actor updates, every loss term of the recipe in them), and the
trained policy's every tensor is compared with a fingerprint recorded from the same command at
commit e8c9852, the tree that trained the published runs (``tests/data/recipe_weights.npz``:
per tensor its sum, its sum of squares and 32 entries at fixed positions). A change to the code
that alters what a recipe learns fails here; a refactor that keeps the computation passes, to
float tolerance (the runs are single-threaded, so on one machine they agree bit for bit).

``python tests/test_recipe_weights.py`` records the fingerprints anew (only for a deliberate
change of what a recipe learns, said in the commit).
"""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch as th

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "recipe_weights.npz"
N_ENTRIES = 32
# name: (algo, env, zoo config, further -params); the paper's recipes and the recommended one
RECIPES = {
    "paper_ctde": ("matd3", "QuadrotorMARL-v0", "matd3.yml", []),
    "paper_sarl": ("caps_td3", "QuadrotorSARL-v0", "caps_td3.yml", []),
    "recommended_ctde": ("matd3", "QuadrotorMARL-v0", "matd3_recommended.yml", []),
    "recommended_dtde": ("matd3", "QuadrotorMARL-v0", "matd3_recommended.yml", ["mode:'dtde'"]),
    "recommended_sarl": ("caps_td3", "QuadrotorSARL-v0", "caps_td3_recommended.yml", []),
}


def train_short(name: str, folder: Path) -> dict[str, np.ndarray]:
    """Train recipe ``name`` for 500 steps with seed 3 through train.py; its policy's tensors."""
    algo, env, conf, params = RECIPES[name]
    cmd = [sys.executable, str(ROOT / "train.py"), "--algo", algo, "--env", env, "--conf-file", str(ROOT / "zoo_configs" / conf),
           "-n", "500", "--seed", "3", "-params", "learning_starts:200", *params, "-f", str(folder), "--eval-freq", "-1", "--threads", "1"]
    done = subprocess.run(cmd, cwd=folder, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-3000:]
    (model,) = folder.glob(f"{algo}/{env}_1/{env}.zip")
    with zipfile.ZipFile(model) as archive, archive.open("policy.pth") as f:
        state = th.load(f, map_location="cpu", weights_only=True)
    return {k: v.detach().double().numpy() for k, v in state.items()}


def fingerprint(tensors: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Per tensor: [sum, sum of squares, N_ENTRIES entries at evenly spaced flat positions]."""
    out = {}
    for key, value in tensors.items():
        flat = value.ravel()
        picks = flat[np.linspace(0, flat.size - 1, N_ENTRIES).astype(int)]
        out[key] = np.concatenate([[flat.sum(), np.square(flat).sum()], picks])
    return out


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(RECIPES))
def test_recipe_trains_the_published_weights(name, tmp_path):
    recorded = np.load(DATA)
    prefix = f"{name}/"
    expected = {k[len(prefix):]: recorded[k] for k in recorded.files if k.startswith(prefix)}
    got = fingerprint(train_short(name, tmp_path))
    assert sorted(got) == sorted(expected), "the policy's tensors changed names or number"
    for key in expected:
        np.testing.assert_allclose(got[key], expected[key], rtol=1e-4, atol=1e-5, err_msg=f"{name}: {key}")


if __name__ == "__main__":
    import tempfile

    arrays = {}
    for recipe in RECIPES:
        with tempfile.TemporaryDirectory() as tmp:
            arrays.update({f"{recipe}/{k}": v for k, v in fingerprint(train_short(recipe, Path(tmp))).items()})
    DATA.parent.mkdir(exist_ok=True)
    np.savez_compressed(DATA, **arrays)
    print(f"wrote {DATA}: {len(arrays)} tensors")
