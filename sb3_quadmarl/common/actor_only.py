"""Actor-only saves: a model written with its actor's weights alone, no critics, target networks,
optimizer moments or replay buffer. SB3's own ``load`` reads one back (the critics rebuilt from the
saved settings and left as initialized), and the model then predicts, evaluates, flies in the zoo's
enjoy and record_video and exports as the full save does; it refuses to train.

The model's ``actor_only`` attribute marks it: saved in the .zip's ``data``, restored by ``load``
before the weights are, so :func:`torch_save_params` names the parameters that save holds.
"""

from __future__ import annotations

import json
import zipfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

ACTOR_ONLY = "actor_only"  # the model attribute (and entry of the .zip's data) that marks an actor-only model
ACTOR_STATE = "actor"  # the one state dict an actor-only save keeps: ``model.actor``'s


class SavedWithoutCritics(RuntimeError):
    """Training, or a full save, asked of a model that was saved without critics."""


def is_actor_only(model: Any) -> bool:
    """Whether ``model`` was loaded from an actor-only save (or is being saved as one).

    :param model: an SB3 model.
    """
    return bool(getattr(model, ACTOR_ONLY, False))


def check_trainable(model: Any, what: str) -> None:
    """Raise :class:`SavedWithoutCritics` (one line) when ``model`` has no trained critics for ``what``.

    :param model: an SB3 model. :param what: what was asked of it (``"learn()"``, ``"a full save"``).
    """
    if is_actor_only(model):
        raise SavedWithoutCritics(_refusal(f"{type(model).__name__} model", what))


def check_trainable_file(path: str | Path, what: str) -> None:
    """Raise :class:`SavedWithoutCritics` (one line) when the model .zip at ``path`` is an actor-only save.

    :param path: a model .zip (one that does not read is left to the loader to refuse).
    :param what: what was asked of it (``"-i"``, a warm start).
    """
    try:
        actor_only = saved_actor_only(path)
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        return
    if actor_only:
        raise SavedWithoutCritics(_refusal(f"model {path}", what))


def _refusal(name: str, what: str) -> str:
    return (f"{name} saved without critics (an actor-only save: no critics, target networks or optimizer state): {what} needs them; "
            "train from a full save or a checkpoint")


def torch_save_params(model: Any, full: tuple[list[str], list[str]]) -> tuple[list[str], list[str]]:
    """What ``model``'s save holds of its torch state (SB3's ``_get_torch_save_params``): the actor's
    state dict for an actor-only model, else ``full``.

    :param model: an SB3 model. :param full: the algorithm's own (state dicts, torch variables).
    """
    return ([ACTOR_STATE], []) if is_actor_only(model) else full


@contextmanager
def saving_as(model: Any, actor_only: bool) -> Iterator[None]:
    """Mark ``model`` actor-only (or not) for the length of one save, then put its mark back.

    :param model: an SB3 model. :param actor_only: whether the save is an actor-only one.
    """
    before = getattr(model, ACTOR_ONLY, False)
    setattr(model, ACTOR_ONLY, actor_only)
    try:
        yield
    finally:
        setattr(model, ACTOR_ONLY, before)


def saved_actor_only(path: str | Path) -> bool:
    """Whether the model .zip at ``path`` is an actor-only save (read from its ``data``, nothing loaded).

    :param path: a model .zip saved by SB3 (checked first with
        :func:`~sb3_quadmarl.common.model_files.saved_policy_class` where that matters).
    """
    with zipfile.ZipFile(path) as archive:
        return bool(json.loads(archive.read("data")).get(ACTOR_ONLY, False))
