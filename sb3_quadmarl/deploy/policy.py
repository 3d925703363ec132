"""An export folder flown as a policy: the joint observation in, the joint action out in the env's
[-1, 1] scale, as the exported model's ``predict`` gives it (evaluate.py ``--export``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from sb3_quadmarl.deploy.actors import ExportError
from sb3_quadmarl.deploy.manifest import MANIFEST
from sb3_quadmarl.deploy.writers import load_export


class ExportedPolicy:
    """The actors of an export folder behind SB3's ``predict``: each agent's runner on its slice of
    the joint observation, its physical action mapped back by the manifest's action map.

    :param folder: an output folder of ``python -m sb3_quadmarl.export``.
    :param threads: threads of each runner (``None``: the runtime's default).
    :raises ExportError: for a folder that is not a complete export.
    """

    def __init__(self, folder: Path, threads: int | None = None) -> None:
        self.folder = Path(folder)
        self.manifest, runners = load_export(self.folder, threads)
        try:
            self._agents = [(runners[a["name"]], slice(*a["observation"]["joint_slice"]), slice(*a["action"]["joint_slice"]))
                            for a in self.manifest["agents"]]
            self.action_dim = max(action.stop for _, _, action in self._agents)
            self._offset, self._scale = np.zeros(self.action_dim), np.ones(self.action_dim)
            for a, (_, _, action) in zip(self.manifest["agents"], self._agents):
                self._offset[action], self._scale[action] = a["action"]["offset"], a["action"]["scale"]
        except (ValueError, KeyError, TypeError) as exc:
            raise ExportError(f"{self.folder / MANIFEST} lacks an agent's slices or action map ({type(exc).__name__}: {exc})") from exc

    @property
    def agent_slices(self) -> list[tuple[str, slice, slice]]:
        """(name, observation slice, action slice) of each agent, in joint-action order."""
        return [(a["name"], obs, action) for a, (_, obs, action) in zip(self.manifest["agents"], self._agents)]

    def physical(self, observation: np.ndarray) -> np.ndarray:
        """The joint action in physical units (N, N m) for joint observations (B, obs_dim) or (obs_dim,)."""
        observation = np.asarray(observation, dtype=np.float32)
        out = np.zeros(observation.shape[:-1] + (self.action_dim,))
        for run, obs, action in self._agents:
            out[..., action] = run(observation[..., obs])
        return out

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: Any = None, deterministic: bool = True):
        """SB3's ``predict``: (joint action in [-1, 1] as float32, ``state``); the actors are deterministic."""
        action = (self.physical(observation) - self._offset) / self._scale
        return np.clip(action, -1.0, 1.0).astype(np.float32), state
