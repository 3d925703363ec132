"""The ``args.yml``/``config.yml`` rl_zoo3 saves beside a run, read with a safe loader."""

from __future__ import annotations

from collections import OrderedDict
from pathlib import Path
from typing import Any

import yaml


class _ZooLoader(yaml.SafeLoader):
    """Safe YAML plus the one Python tag rl_zoo3 writes (an OrderedDict of pairs)."""


_ZooLoader.add_constructor("tag:yaml.org,2002:python/object/apply:collections.OrderedDict",
                           lambda loader, node: OrderedDict(loader.construct_sequence(node, deep=True)[0]))


def read_zoo_yaml(path: Path) -> dict[str, Any]:
    """A file rl_zoo3 saved, as a plain dict; ``ValueError`` if it is not a mapping.

    :param path: the file.
    """
    data = yaml.load(Path(path).read_text(), Loader=_ZooLoader)  # noqa: S506 - a SafeLoader subclass
    if not isinstance(data, dict):
        raise ValueError(f"{path} is not a mapping of zoo settings")
    return dict(data)
