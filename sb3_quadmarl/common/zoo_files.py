"""The settings rl_zoo3 saves beside a run (``<run>/<env>/args.yml`` and ``config.yml``), read as
plain dicts with a safe loader: the zoo writes them as an ``OrderedDict`` Python tag, which
``yaml.safe_load`` refuses and ``yaml.unsafe_load`` would execute."""

from __future__ import annotations

from collections import OrderedDict
from pathlib import Path
from typing import Any

import yaml


class _ZooLoader(yaml.SafeLoader):
    """Safe YAML plus the one Python tag rl_zoo3 writes (an OrderedDict of pairs)."""


def _ordered_dict(loader: yaml.SafeLoader, node: yaml.Node) -> OrderedDict:
    (pairs,) = loader.construct_sequence(node, deep=True)
    return OrderedDict((k, v) for k, v in pairs)


_ZooLoader.add_constructor("tag:yaml.org,2002:python/object/apply:collections.OrderedDict", _ordered_dict)


def read_zoo_yaml(path: Path) -> dict[str, Any]:
    """An ``args.yml`` / ``config.yml`` that rl_zoo3 saved, as a plain dict; ``ValueError`` if it
    is not a mapping.

    :param path: the file.
    """
    data = yaml.load(Path(path).read_text(), Loader=_ZooLoader)  # noqa: S506 - a SafeLoader subclass
    if not isinstance(data, dict):
        raise ValueError(f"{path} is not a mapping of zoo settings")
    return dict(data)

