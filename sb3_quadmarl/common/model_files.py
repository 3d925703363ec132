"""A saved model's .zip, checked before SB3 loads it, with one-line errors."""

from __future__ import annotations

import json
import zipfile
import zlib
from pathlib import Path
from typing import Any

from stable_baselines3 import TD3
from stable_baselines3.common.save_util import json_to_data


def model_zip(path: str | Path) -> Path:
    """The file SB3's ``load`` would open for ``path``: ``path`` itself, else ``path.zip``.

    :param path: a model path, with or without its ``.zip``.
    """
    path = Path(path)
    with_suffix = Path(f"{path}.zip")
    return with_suffix if not path.exists() and with_suffix.exists() else path


def saved_policy_class(path: str | Path) -> type:
    """The policy class a model .zip was saved with, after checking every member's CRC;
    ``FileNotFoundError`` for a missing file, a one-line ``ValueError`` for anything else.

    :param path: a model path, with or without its ``.zip``.
    """
    path = model_zip(path)
    if not path.exists():
        raise FileNotFoundError(f"model file {path} does not exist")
    if path.is_dir():
        raise ValueError(f"model {path} is a directory, not a model .zip (give the .zip inside it, e.g. {path}/<env>.zip)")
    try:
        with zipfile.ZipFile(path) as archive:
            bad = archive.testzip()  # the first member whose CRC fails, e.g. a file cut short
            if bad is not None:
                raise ValueError(f"model {path} is corrupt: its member {bad!r} fails its checksum; save or copy it again")
            entry = json.loads(archive.read("data")).get("policy_class")
    except (zipfile.BadZipFile, EOFError, OSError, zlib.error) as exc:
        raise ValueError(f"model {path} is not a readable .zip (truncated or corrupt: {exc}); save or copy it again") from exc
    except (KeyError, json.JSONDecodeError) as exc:
        # a zip cut short can still open: SB3's members are zips themselves, whose end record then stands in
        raise ValueError(f"model {path} is not a complete Stable-Baselines3 model .zip (no readable 'data' entry: truncated, "
                         "corrupt or another kind of zip); save or copy it again") from exc
    policy = json_to_data(json.dumps({"policy_class": entry})).get("policy_class") if isinstance(entry, dict) else None
    if not isinstance(policy, type):
        raise ValueError(f"model {path} names no policy class that can be imported here (saved: {entry!r})")
    return policy


def saved_algorithm(policy: type, algorithms: dict[str, Any]) -> str | None:
    """The name in ``algorithms`` whose own policy is nearest in ``policy``'s MRO, else ``None``.

    :param policy: a saved policy class.
    :param algorithms: name -> algorithm class (with ``policy_aliases``).
    """
    ranks = {}
    for name, cls in algorithms.items():
        own = [p for p in cls.policy_aliases.values() if p in policy.__mro__]
        if own:
            ranks[name] = min(policy.__mro__.index(p) for p in own)
    return min(ranks, key=ranks.get, default=None)


def td3_family() -> dict[str, type]:
    """SB3's TD3 and every subclass that names its own policies, by class name, parents first."""
    family, queue = {}, [TD3]
    while queue:
        cls = queue.pop(0)
        if cls is TD3 or "policy_aliases" in vars(cls):
            family.setdefault(cls.__name__, cls)
        queue.extend(cls.__subclasses__())
    return family


def check_loads_as(cls: type, path: str | Path) -> None:
    """A one-line ``ValueError`` naming the class that saved the model at ``path`` when ``cls``
    did not (its policy is none of ``cls.policy_aliases``' nor a subclass of one).

    :param cls: the algorithm class asked to load it.
    :param path: the model path.
    """
    policy = saved_policy_class(path)
    if any(issubclass(policy, own) for own in cls.policy_aliases.values()):
        return
    saved_by = saved_algorithm(policy, td3_family())
    raise ValueError(f"model {model_zip(path)} is a {saved_by or 'model of another algorithm'} model (policy {policy.__name__}), "
                     f"not {cls.__name__}; load it with {saved_by or 'the class that saved it'}")
