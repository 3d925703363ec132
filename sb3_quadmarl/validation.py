"""The valid range of every env option, init option, protocol setting and hyperparameter
(:data:`RANGES`), and the check that reads it: gym.make, train.py's pre-check and evaluate.py
refuse a value out of range with one ``ValueError`` line naming the option, its range and the value.

Numbers are ints or floats (numpy's too), never bools or strings (a YAML ``1e-4`` is a string).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

LABELS = {"env": "env option", "init": "init option", "hyperparameter": "hyperparameter", "protocol": "protocol option"}


@dataclass(frozen=True)
class Range:
    """What one option accepts.

    :param kind: ``"real"`` (finite number), ``"int"`` (whole number), ``"bool"``, ``"dict"``,
        ``"choice"`` (one of ``choices``) or ``"nested"`` (a dict of options its own section checks).
    :param low: lower bound (``None``: none). :param low_open: whether ``low`` itself is excluded.
    :param high: upper bound (``None``: none). :param high_open: whether ``high`` itself is excluded.
    :param none_ok: ``None`` is accepted too (the option's "off").
    :param extra: values accepted besides the range (``gradient_steps=-1``).
    :param choices: the names a ``"choice"`` accepts, or a function returning them (a registry).
    :param items: ``"one"``, ``"per_agent"`` (one value or a list, one per agent), ``"list"``
        (a non-empty list) or a number n (exactly n values).
    :param with_unit: a ``(n, unit)`` pair with one of these units is accepted too (``train_freq``).
    :param schedule: a callable or ``"lin_<value>"`` (rl_zoo3's schedule) is accepted too.
    :param below: the flight bound (``x_lim``, ``v_lim``, ``W_lim``) the value must stay under.
    :param note: what the value is, quoted in the error.
    """

    kind: str = "real"
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    none_ok: bool = False
    extra: tuple = ()
    choices: tuple[str, ...] | Callable[[], list[str]] = ()
    items: str | int = "one"
    with_unit: tuple[str, ...] = ()
    schedule: bool = False
    below: str | None = None
    note: str = ""

    def describe(self) -> str:
        """The accepted values in words, e.g. ``a finite number in (0, 1]``."""
        if self.kind in ("real", "int"):
            text = "a finite number" if self.kind == "real" else "an integer"
            if self.low is not None and self.high is not None:
                text += f" in {'(' if self.low_open else '['}{_num(self.low)}, {_num(self.high)}{')' if self.high_open else ']'}"
            elif self.low is not None:
                text += f" {'>' if self.low_open else '>='} {_num(self.low)}"
            elif self.high is not None:
                text += f" {'<' if self.high_open else '<='} {_num(self.high)}"
        else:
            text = {"bool": "true or false", "dict": "a dict", "nested": "a dict of options",
                    "choice": f"one of {self.choice_list()}"}[self.kind]
        if self.items == "per_agent":
            text += ", or a list of such (one per agent)"
        elif self.items == "list":
            text = f"a non-empty list of {_plural(text)}"
        elif isinstance(self.items, int):
            text = f"{self.items} {_plural(text)}"
        alternatives = [repr(v) for v in self.extra] + (["None"] if self.none_ok else [])
        if self.schedule:
            alternatives.append("'lin_<value>'")
        if self.with_unit:
            alternatives.append(f"a pair (n, unit) with unit one of {list(self.with_unit)}")
        return text + "".join(f" or {a}" for a in alternatives)

    def choice_list(self) -> list[str]:
        """The names a ``"choice"`` accepts now."""
        return list(self.choices()) if callable(self.choices) else list(self.choices)

    def accepts(self, value: Any) -> bool:
        """Whether ``value`` is in range (items, alternatives and all)."""
        if value is None:
            return self.none_ok
        if _number(value) is not None and any(_number(value) == _number(v) for v in self.extra):
            return True
        if self.schedule and (callable(value) or self._scalar_ok(_lin_value(value))):
            return True
        if self.with_unit and isinstance(value, (list, tuple)) and len(value) == 2:
            return self._scalar_ok(value[0]) and value[1] in self.with_unit
        if self.items == "one":
            return self._scalar_ok(value)
        is_list = isinstance(value, (list, tuple)) or (hasattr(value, "ndim") and getattr(value, "ndim", 0) == 1)
        if self.items == "per_agent":
            return self._scalar_ok(value) or (is_list and len(value) > 0 and all(self._scalar_ok(v) for v in value))
        return is_list and len(value) > 0 and (not isinstance(self.items, int) or len(value) == self.items) and all(map(self._scalar_ok, value))

    def check(self, value: Any, name: str, label: str) -> None:
        """Raise a one-line ``ValueError`` naming ``label name`` when ``value`` is out of range.

        :param value: the value. :param name: the option's name (empty for a flag).
        :param label: what the option is (``"env option"``), or a flag (``"--duration"``).
        """
        if self.accepts(value):
            return
        who = f"{label} {name}".strip()
        if self.kind == "choice" and isinstance(value, str):  # "unknown physics backend 'warp'", as the registry says it
            raise ValueError(f"{who}: unknown {self.note or 'value'} {value!r}; available: {self.choice_list()}")
        note = f" ({self.note})" if self.note else ""
        raise ValueError(f"{who} must be {self.describe()}{note}, got {value!r}")

    def _scalar_ok(self, value: Any) -> bool:
        if self.kind == "bool":
            return isinstance(value, (bool, np.bool_))
        if self.kind in ("dict", "nested"):
            return isinstance(value, Mapping) or (self.kind == "nested" and hasattr(value, "__dataclass_fields__"))
        if self.kind == "choice":
            return isinstance(value, str) and value in self.choice_list()
        x = _number(value)
        if x is None or not math.isfinite(x) or (self.kind == "int" and x != int(x)):
            return False
        if self.low is not None and (x < self.low or (self.low_open and x == self.low)):
            return False
        return self.high is None or not (x > self.high or (self.high_open and x == self.high))


def _number(value: Any) -> float | None:
    """``value`` as a float when it is an int or float (numpy's too, not bools nor strings), else None."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        return None
    return float(value)


def _lin_value(value: Any) -> float | None:
    """The number of rl_zoo3's linear schedule ``"lin_<number>"``, else None."""
    try:
        return float(value[4:]) if isinstance(value, str) and value.startswith("lin_") else None
    except ValueError:
        return None


def _num(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else repr(x)


def _plural(text: str) -> str:
    return text.replace("a finite number", "finite numbers").replace("an integer", "integers")


def _backend_names() -> list[str]:
    from sb3_quadmarl.physics import backend_names  # a backend registered later counts

    return backend_names()


_POSITIVE = dict(low=0.0, low_open=True)
_HALF_WIDTH = dict(low=0.0)
_COUNT = Range("int", low=1)

RANGES: dict[str, dict[str, Range]] = {
    # QuadrotorEnvConfig (gym.make keywords); meanings and units in its docstring
    "env": {
        "alpha": Range(low=0.0, note="leak of the integrals [1/s]"),
        "k_x_abs": Range(low=0.0, note="a reward weight"),
        "domain_randomization": Range("bool"),
        # m (1 - spread) must stay positive
        "randomization_spread": Range(low=0.0, high=1.0, high_open=True, note="relative half-width of domain randomization"),
        "nominal": Range("nested", note="QuadrotorParams or a dict of its fields, which it checks"),
        "init": Range("nested", note="the init options, section 'init'"),
        "physics": Range("choice", choices=_backend_names, note="physics backend"),
        "physics_kwargs": Range("dict", note="keywords of the physics backend, which it checks"),
        "dt": Range(**_POSITIVE, note="control period [s]"),
        # gym.make's keyword, not a config field: the training episodes' length (evaluation keeps its own)
        "max_episode_steps": Range("int", low=1, note="training episode length [steps]"),
    },
    # InitialStateDistribution (the env option init): training starts around the goal
    "init": {
        "hover_probability": Range(low=0.0, high=1.0, note="a probability"),
        "position": Range(**_HALF_WIDTH, below="x_lim", note="a half-width [m]"),
        "velocity": Range(**_HALF_WIDTH, below="v_lim", note="a half-width [m/s]"),
        "tilt_deg": Range(**_HALF_WIDTH, high=180.0, note="a half-width [deg]"),
        "body_rate": Range(**_HALF_WIDTH, below="W_lim", note="a half-width [rad/s]"),
        "yaw_error_deg": Range(**_HALF_WIDTH, high=180.0, note="a half-width [deg]; 180 is a uniform heading"),
    },
    # the evaluation protocol (ProtocolConfig; evaluate.py's flags)
    "protocol": {
        "n_starts": Range("int", low=1, note="starts per initial heading error"),
        "yaw0_deg": Range(items="list", note="initial heading errors [deg]"),
        "duration_s": Range(**_POSITIVE, note="episode length [s]"),
        "cube": Range(low=0.0, note="edge of the start cube [m]"),
        "seed": Range("int", low=0, note="seed of the starts"),
        "goal_x": Range(items=3, note="goal position [m]"),
        "goal_heading_deg": Range(note="commanded heading [deg]"),
    },
    # algorithm keywords (TD3, CAPSTD3, MATD3) and the zoo's own keys, as a config file gives them
    "hyperparameter": {
        "n_timesteps": Range("int", **_POSITIVE, note="env steps to train"),
        "learning_rate": Range(**_POSITIVE, schedule=True, note="the initial learning rate"),
        "gamma": Range(low=0.0, high=1.0, low_open=True, note="the discount factor"),
        "agent_gamma": Range(low=0.0, high=1.0, low_open=True, items="per_agent", none_ok=True, note="each agent's discount factor"),
        "tau": Range(low=0.0, high=1.0, low_open=True, note="the Polyak coefficient of the target update"),
        "buffer_size": _COUNT,
        "batch_size": _COUNT,
        "learning_starts": Range("int", low=0, note="env steps before the first update"),
        "policy_delay": _COUNT,
        "train_freq": Range("int", low=1, with_unit=("step", "episode")),
        "gradient_steps": Range("int", low=1, extra=(-1,), note="-1: as many as env steps"),
        "n_steps": _COUNT,
        "target_policy_noise": Range(low=0.0, note="a standard deviation"),
        "target_noise_clip": Range(low=0.0),
        "noise_type": Range("choice", choices=("normal", "ornstein-uhlenbeck"), note="noise type"),
        "noise_std": Range(low=0.0, note="a standard deviation"),
        "final_action_noise": Range(low=0.0, none_ok=True, note="a standard deviation"),
        "noise_decay_steps": Range("int", low=1, none_ok=True),
        "max_grad_norm": Range(**_POSITIVE, none_ok=True),
        "lambda_t": Range(low=0.0, items="per_agent", note="a regularizer weight"),
        "lambda_s": Range(low=0.0, items="per_agent", note="a regularizer weight"),
        "lambda_m": Range(low=0.0, items="per_agent", note="a regularizer weight"),
        "lambda_sym": Range(low=0.0, items="per_agent", note="a regularizer weight"),
        "mirror_batch": Range(low=0.0, high=1.0, note="a fraction of the batch"),
        "critic_zoom": Range("dict", none_ok=True),
        "caps_sigma": Range(low=0.0, note="a standard deviation"),
        "mode": Range("choice", choices=("ctde", "dtde"), note="MATD3 mode"),
        "mixed_precision": Range("bool"),
        "flush_denormal": Range("bool"),
        "equivariant_actor": Range("bool", items="per_agent"),
        "optimize_memory_usage": Range("bool"),
        "sgdr_kwargs": Range("dict", none_ok=True),
        "n_envs": _COUNT,
        "frame_stack": _COUNT,
        "stats_window_size": _COUNT,
        "verbose": Range("int", low=0),
        "seed": Range("int", low=0, none_ok=True),
    },
}


def check(section: str, name: str, value: Any, label: str | None = None) -> None:
    """Check one option against its row; an option without a row passes.

    :param section: a key of :data:`RANGES`. :param name: the option. :param value: its value.
    :param label: a command-line flag naming the option in the error (``"--duration"``).
    """
    if (row := RANGES[section].get(name)) is not None:
        row.check(value, "" if label else name, label or LABELS[section])


def check_fields(section: str, obj: Any) -> None:
    """Check every field of the dataclass instance ``obj`` against ``section``, in field order."""
    for f in fields(obj):
        check(section, f.name, getattr(obj, f.name))


def check_below(section: str, obj: Any, bounds: Mapping[str, float]) -> None:
    """Check that ``obj``'s value of every row of ``section`` with a ``below`` bound is under ``bounds[below]``."""
    for name, row in RANGES[section].items():
        if row.below is not None and not getattr(obj, name) < bounds[row.below]:
            raise ValueError(f"{LABELS[section]} {name} must be < the flight bound {row.below} = {bounds[row.below]!r} "
                             f"(a start at or past it crashes on its first step), got {getattr(obj, name)!r}")


__all__ = ["LABELS", "RANGES", "Range", "check", "check_below", "check_fields"]
