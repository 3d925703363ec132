"""Trained agents that ship with the repo, in rl_zoo3's layout, and the check that they still fly the
numbers recorded for them.

    python -m sb3_quadmarl.trained_agents ship logs/matd3/QuadrotorMARL-v0_1      # -> trained_agents/matd3/QuadrotorMARL-v0_<next id>/
    python -m sb3_quadmarl.trained_agents ship runs/recommended/ctde_seed0 trained_agents --id 1
    python -m sb3_quadmarl.trained_agents recompute                              # every shipped agent, its whole protocol
    python -m sb3_quadmarl.trained_agents recompute --n-starts 2                 # the first 2 starts of each, in the ODE

An entry ``<folder>/<algo>/<env>_<id>/`` holds what the zoo's loaders read, as train.py writes it:
``<env>.zip`` (an actor-only save unless ``--full``), ``<env>/config.yml`` and ``<env>/args.yml``,
so enjoy, record_video, evaluate.py and the export take ``-f <folder>`` as they take ``-f logs``.
Beside them ``manifest.json``: the recipe, seed, steps, code, the protocol's settings and numbers
(the run's ``result.json`` ones where it has them) and each start's own values, flown at ship time
from the shipped file, which ``recompute`` compares against. Nothing that exists is overwritten.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from collections import OrderedDict
from dataclasses import dataclass, fields
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from rl_zoo3.utils import get_latest_run_id

from sb3_quadmarl import zoo
from sb3_quadmarl.callbacks import BEST_PROTOCOL_MODEL
from sb3_quadmarl.deploy.manifest import jsonable, sha256
from sb3_quadmarl.deploy.sources import run_settings
from sb3_quadmarl.evaluation.protocol import ProtocolConfig, ProtocolRow, format_table
from sb3_quadmarl.experiments.plan import Evaluation
from sb3_quadmarl.experiments.runs import RESULT, code_version, evaluate_policy_protocol
from sb3_quadmarl.resume import checkpoint_dir

FOLDER = Path("trained_agents")
MANIFEST = "manifest.json"
MANIFEST_VERSION = 1
MODELS = {"final": "{env}.zip", "best": "best_model.zip", "best_protocol": BEST_PROTOCOL_MODEL}  # --model -> file in the run
# |recorded - recomputed| allowed in cm and deg: the protocol is deterministic (bit for bit on one machine); float32 kernels
# that differ with the batch size or the CPU move an action by an ulp, a flight's means by ~1e-6; counts match exactly
TOLERANCE = 1e-4
ROW_KEYS = ("ex_cm", "eb1_deg", "crashes", "ex_final_cm", "eb1_final_deg")  # compared per physics and psi0
START_KEYS = ("ex_cm", "eb1_deg", "steps", "crashed", "ex_final_cm", "eb1_final_deg")  # compared per start
PROTOCOL_KEYS = ("protocol_starts", "yaw0_deg", "physics")  # the Evaluation fields the protocol runs on


class ShipError(ValueError):
    """A run that cannot be shipped, or a trained_agents folder that cannot be recomputed, with the reason."""


@dataclass
class FinishedRun:
    """A finished zoo run and what it recorded.

    :param run_dir: the run folder (train.py's ``logs/<algo>/<env>_<id>`` or a reproduce.py run).
    :param algo: its zoo algorithm. :param env_id: its env id. :param model_path: the model to ship.
    :param which: which of its models (a key of ``MODELS``).
    :param args: its ``<env>/args.yml``. :param config: its ``<env>/config.yml``.
    :param result: its ``result.json`` (reproduce.py's), None for a train.py run.
    """

    run_dir: Path
    algo: str
    env_id: str
    model_path: Path
    which: str
    args: dict[str, Any]
    config: dict[str, Any]
    result: dict[str, Any] | None

    @property
    def env_kwargs(self) -> dict[str, Any]:
        """The env options it trained with, by the zoo's rule: ``args.yml``'s where given, else the config's."""
        given = self.args.get("env_kwargs")
        return dict(given if given is not None else self.config.get("env_kwargs") or {})

    @property
    def train_steps(self) -> int:
        """Its training budget: ``result.json``'s, else ``-n``, else the config's ``n_timesteps``."""
        if self.result is not None:
            return int(self.result["train_steps"])
        n = int(self.args.get("n_timesteps") or -1)
        return n if n > 0 else int(self.config["n_timesteps"])

    def recorded_rows(self) -> dict[str, list[dict]] | None:
        """The protocol rows ``result.json`` recorded for this model, per physics (None without)."""
        return None if self.result is None else self.result.get("protocol", {}).get(self.which)


def finished_run(run_dir: Path, algo: str | None = None, env_id: str | None = None, which: str = "final") -> FinishedRun:
    """The finished run at ``run_dir``; a one-line ``ShipError`` for a folder that holds no finished model.

    :param run_dir: a zoo run folder. :param algo: its algorithm (default: its ``args.yml``'s; checked).
    :param env_id: its env (likewise). :param which: the model to ship (a key of ``MODELS``).
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ShipError(f"{run_dir} is not a folder (give a run folder: logs/<algo>/<env>_<id>, or a reproduce.py run)")
    try:
        args, config = run_settings(run_dir)
    except ValueError as exc:
        raise ShipError(f"{run_dir} is not a zoo run folder ({exc})") from exc
    for flag, given, saved in (("--algo", algo, args.get("algo")), ("--env", env_id, args.get("env"))):
        if given is not None and given != saved:
            raise ShipError(f"{flag} {given} contradicts {run_dir}, a {saved} run; leave {flag} out")
    algo, env_id = args.get("algo"), args.get("env")
    if algo not in zoo.OUR_ALGOS:
        raise ShipError(f"{run_dir} is a {algo} run; trained agents ship {sorted(zoo.OUR_ALGOS)} models")
    if (failed := run_dir / "FAILED").exists():
        raise ShipError(f"{run_dir} holds no finished model: the run failed ({failed.read_text().strip().splitlines()[0]})")
    model_path = run_dir / MODELS[which].format(env=env_id)
    if not model_path.exists():
        raise ShipError(f"{run_dir} holds no finished model: no {model_path.name} (still training, or stopped before its final save)")
    if checkpoint_dir(run_dir) is not None:
        raise ShipError(f"{run_dir} holds no finished model: it stopped before its end and its checkpoint/ is still there "
                        f"(continue it: python train.py --resume {run_dir}, or benchmarks/reproduce.py)")
    if config.get("normalize"):
        raise ShipError(f"{run_dir} trained with VecNormalize (normalize: {config['normalize']}); the protocol flies raw observations")
    result = json.loads(path.read_text()) if (path := run_dir / RESULT).exists() else None
    return FinishedRun(run_dir, algo, env_id, model_path, which, args, config, result)


def _evaluation(run: FinishedRun, given: dict[str, Any] | None) -> Evaluation:
    """The protocol to fly: ``result.json``'s (nothing ``given`` may change it), else ``given`` over the defaults."""
    if run.result is not None:
        if given:
            raise ShipError(f"{run.run_dir}/{RESULT} fixes the protocol the run was evaluated on; leave out {sorted(given)}")
        saved = run.result["evaluation"]
        return Evaluation(**{f.name: tuple(saved[f.name]) if isinstance(saved.get(f.name), list) else saved[f.name]
                             for f in fields(Evaluation) if f.name in saved})
    return Evaluation(**{k: tuple(v) if isinstance(v, list) else v for k, v in (given or {}).items()})


def _zoo_args(run: FinishedRun, out: Path) -> None:
    """``args.yml`` as the run saved it; one without ``env_kwargs`` (reproduce.py's) gets it as None,
    as the zoo writes it (its enjoy and record_video read that key)."""
    source = run.run_dir / run.env_id / "args.yml"
    if "env_kwargs" in run.args:
        shutil.copyfile(source, out)
        return
    args = {**run.args, "env_kwargs": None}
    out.write_text(yaml.dump(OrderedDict((key, args[key]) for key in sorted(args))))


def _recipe(run: FinishedRun) -> dict[str, Any]:
    """The zoo config file (under ``zoo_configs/`` where it lies there) and the overrides laid over it."""
    conf = Path(str(run.args.get("conf_file") or ""))
    name = f"zoo_configs/{conf.name}" if conf.parent.name == "zoo_configs" else str(conf) or None
    recipe = {"conf_file": name, "hyperparams": jsonable(run.args.get("hyperparams") or {})}
    if run.result is not None:
        recipe.update({key: run.result.get(key) for key in ("recipe", "arm", "method")})
    return recipe


def _differences(recorded: dict[str, list[dict]], now: dict[str, list[dict]], n_starts: int | None = None) -> list[str]:
    """What differs beyond ``TOLERANCE``: the rows' ``ROW_KEYS``, or with ``n_starts`` the first
    ``n_starts`` starts' ``START_KEYS``, per physics of ``now`` and psi0."""
    out = []
    for physics, rows in now.items():
        for old, new in zip(recorded[physics], rows, strict=True):
            where = f"{physics} psi0 {old['yaw0_deg']:.0f}"
            if n_starts is None:
                out += [f"{where}: {key} {old[key]} recorded, {new[key]} now" for key in ROW_KEYS if not _close(old[key], new[key])]
                continue
            for key in START_KEYS:
                bad = [k for k, (a, b) in enumerate(zip(old["per_start"][key][:n_starts], new["per_start"][key], strict=True)) if not _close(a, b)]
                out += [f"{where} start {k}: {key} {old['per_start'][key][k]} recorded, {new['per_start'][key][k]} now" for k in bad]
    return out


def _close(a: Any, b: Any) -> bool:
    if a is None or b is None or isinstance(a, bool) or isinstance(b, bool):
        return a == b
    return abs(float(a) - float(b)) <= TOLERANCE


def free_entry(folder: Path, algo: str, env_id: str, exp_id: int | None = None) -> Path:
    """``<folder>/<algo>/<env>_<id>``, a one-line ``ShipError`` where it exists: nothing is overwritten.

    :param folder: the trained-agents folder. :param algo: the zoo algorithm. :param env_id: the env id.
    :param exp_id: the id (default: the next free one, as the zoo numbers its runs).
    """
    parent = Path(folder) / algo
    exp_id = get_latest_run_id(str(parent), env_id) + 1 if exp_id is None else exp_id
    if exp_id < 1:
        raise ShipError(f"--id must be 1 or more (the zoo's run ids), got {exp_id}")
    entry = parent / f"{env_id}_{exp_id}"
    if entry.exists():
        raise ShipError(f"{entry} exists; shipping never overwrites: give another --id, or leave --id out for the next free one")
    return entry


def ship(run_dir: Path, folder: Path = FOLDER, algo: str | None = None, env_id: str | None = None, exp_id: int | None = None,
         which: str = "final", full: bool = False, protocol: dict[str, Any] | None = None) -> Path:
    """Make ``<folder>/<algo>/<env>_<id>/`` from a finished run; returns it. The shipped file flies the
    protocol once (each start's values go to the manifest) and must give ``result.json``'s numbers.

    :param run_dir: the run folder. :param folder: the trained-agents folder.
    :param algo: the run's algorithm (default: its own). :param env_id: its env (likewise).
    :param exp_id: the entry's id (default: the next free one, as the zoo numbers runs); an
        existing entry is refused. :param which: the run's model to ship (a key of ``MODELS``).
    :param full: ship the full save (critics and optimizer state: trains on) instead of the actor alone.
    :param protocol: ``Evaluation`` fields of the protocol for a run without ``result.json``.
    """
    run = finished_run(run_dir, algo, env_id, which)
    ev = _evaluation(run, protocol)
    try:
        ProtocolConfig(n_starts=ev.protocol_starts, yaw0_deg=tuple(ev.yaw0_deg))  # its ranges, before anything flies
    except ValueError as exc:
        raise ShipError(str(exc)) from exc
    entry = free_entry(folder, run.algo, run.env_id, exp_id)
    exp_id = int(entry.name.rsplit("_", 1)[1])
    cls = zoo.algorithm_class(run.algo)
    model = _load(cls, run.model_path)
    if full and model.actor_only:
        raise ShipError(f"{run.model_path} is an actor-only save: there is no full save to ship")
    with tempfile.TemporaryDirectory(prefix="ship-") as tmp:
        staged = Path(tmp) / entry.name
        (staged / run.env_id).mkdir(parents=True)
        model_file = staged / f"{run.env_id}.zip"
        if full:
            shutil.copyfile(run.model_path, model_file)
        else:
            model.save(model_file, actor_only=True)
        shutil.copyfile(run.run_dir / run.env_id / "config.yml", staged / run.env_id / "config.yml")
        _zoo_args(run, staged / run.env_id / "args.yml")
        shipped = cls.load(model_file, device="cpu")
        model.observation_space.seed(0)
        obs = np.stack([model.observation_space.sample() for _ in range(256)])
        if not np.array_equal(shipped.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0]):
            raise ShipError(f"the shipped save of {run.model_path} acts unlike the model itself; nothing shipped")
        print(f"flying {run.model_path} through the protocol ({ev.protocol_starts} starts x psi0 {list(ev.yaw0_deg)} on {list(ev.physics)})")
        rows, _ = evaluate_policy_protocol(shipped, zoo.TASK_OF_ENV[run.env_id], ev, run.env_kwargs, per_start=True)
        recorded = run.recorded_rows()
        if recorded is not None:
            if bad := _differences(recorded, rows):
                raise ShipError(f"the shipped model does not fly the numbers {run.run_dir}/{RESULT} recorded ({len(bad)} differ beyond "
                                f"{TOLERANCE}, e.g. {bad[0]}): the code changed since it was evaluated; nothing shipped")
            rows = {physics: [{**old, "per_start": new["per_start"]} for old, new in zip(recorded[physics], rows[physics])] for physics in rows}
        manifest = {
            "manifest_version": MANIFEST_VERSION, "algo": run.algo, "env": run.env_id, "id": exp_id,
            "model": {"file": model_file.name, "which": which, "actor_only": not full, "bytes": model_file.stat().st_size,
                      "sha256": sha256(model_file), "num_timesteps": int(model.num_timesteps)},
            "recipe": _recipe(run), "seed": run.args.get("seed"), "train_steps": run.train_steps, "env_kwargs": jsonable(run.env_kwargs),
            "code": {"trained_by": (run.result or {}).get("trained_by"), "evaluated_by": (run.result or {}).get("code"), "shipped_by": code_version()},
            "source": {"run_dir": str(run.run_dir.resolve()), "made_by": "benchmarks/reproduce.py" if run.result is not None else "train.py"},
            "shipped_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "protocol": {"evaluation": {key: jsonable(getattr(ev, key)) for key in PROTOCOL_KEYS},
                         "recorded_by": RESULT if recorded is not None else "ship", "rows": rows},
        }
        (staged / MANIFEST).write_text(json.dumps(manifest, indent=1))
        entry.parent.mkdir(parents=True, exist_ok=True)
        try:
            entry.mkdir()  # claims the id: a folder made since the check above is not written into
        except FileExistsError as exc:
            raise ShipError(f"{entry} exists; shipping never overwrites: give another --id") from exc
        for path in sorted(staged.rglob("*")):
            target = entry / path.relative_to(staged)
            target.mkdir() if path.is_dir() else shutil.copyfile(path, target)
    print_rows(f"{entry}", rows)
    return entry


def _load(cls: type, path: Path) -> Any:
    """``cls.load(path)`` on the CPU, a file that is no model of ``cls`` refused in one line."""
    try:
        return cls.load(path, device="cpu")
    except (OSError, ValueError) as exc:
        raise ShipError(f"cannot load {path} as {cls.__name__}: {exc}") from exc


def print_rows(name: str, rows: dict[str, list[dict]]) -> None:
    """The protocol's table (evaluate.py's) per physics.

    :param name: what the rows are of. :param rows: protocol rows (``ProtocolRow.to_dict()``) per physics.
    """
    for physics, per_psi in rows.items():
        print(format_table([ProtocolRow(**{k: v for k, v in row.items() if k != "per_start"}) for row in per_psi], f"{name} ({physics})"))


def entries(folder: Path) -> list[Path]:
    """The shipped agents under ``folder``: every ``<algo>/<env>_<id>/`` with a manifest, in order.

    :param folder: a trained-agents folder.
    """
    return sorted(path.parent for path in Path(folder).glob(f"*/*/{MANIFEST}"))


def _subset(row: dict, n: int) -> dict[str, float]:
    """ex_cm, eb1_deg (means over all flown steps, as the protocol's) and crashes of a row's first ``n`` starts."""
    starts = row["per_start"]
    steps = np.asarray(starts["steps"][:n], dtype=float)
    return {"ex_cm": float(np.dot(starts["ex_cm"][:n], steps) / steps.sum()), "eb1_deg": float(np.dot(starts["eb1_deg"][:n], steps) / steps.sum()),
            "crashes": int(sum(starts["crashed"][:n]))}


def recompute_entry(entry: Path, n_starts: int | None = None, physics: list[str] | None = None) -> tuple[bool, str]:
    """Fly a shipped agent through its manifest's protocol; (whether it matches, the report).

    :param entry: the agent's folder (``<folder>/<algo>/<env>_<id>``).
    :param n_starts: fly only the first ``n_starts`` starts of each psi0 and compare them start by
        start (default: all, compared as the recorded means).
    :param physics: the physics to fly (default: the recorded ones; with fewer starts, those of them
        whose starts fly alone: PyBullet's starts share one sensor-noise stream, so a start's flight
        depends on how many fly beside it).
    """
    manifest = json.loads((entry / MANIFEST).read_text())
    protocol, recorded = manifest["protocol"], manifest["protocol"]["rows"]
    n_recorded = protocol["evaluation"]["protocol_starts"]
    n = n_recorded if n_starts is None else n_starts
    if not 1 <= n <= n_recorded:
        raise ShipError(f"--n-starts must be in [1, {n_recorded}] for {entry} (it recorded {n_recorded} starts), got {n}")
    partial = n < n_recorded
    chosen = list(physics) if physics is not None else [p for p in recorded if not (partial and p == "pybullet")]
    if unknown := sorted(set(chosen) - set(recorded)):
        raise ShipError(f"{entry} recorded no {unknown} numbers; it has {sorted(recorded)}")
    if partial and "pybullet" in chosen:
        raise ShipError(f"pybullet starts share one sensor-noise stream, so the first {n} of {n_recorded} fly otherwise alone: "
                        "recompute pybullet with all its starts (leave --n-starts out)")
    if not chosen:
        raise ShipError(f"{entry}: no physics to recompute with {n} of {n_recorded} starts (it recorded {sorted(recorded)})")
    model_path = entry / manifest["model"]["file"]
    problems = [] if sha256(model_path) == manifest["model"]["sha256"] else [f"{model_path.name} is not the file shipped (its sha256 differs)"]
    ev = Evaluation(protocol_starts=n, yaw0_deg=tuple(protocol["evaluation"]["yaw0_deg"]), physics=tuple(chosen))
    model = _load(zoo.algorithm_class(manifest["algo"]), model_path)
    now, _ = evaluate_policy_protocol(model, zoo.TASK_OF_ENV[manifest["env"]], ev, manifest["env_kwargs"], per_start=True)
    problems += _differences(recorded, now, n if partial else None)
    lines = [f"{entry}: {manifest['algo']} on {manifest['env']}, seed {manifest['seed']}, {manifest['train_steps']} steps, "
             f"{n} of {n_recorded} starts" + (" (compared start by start)" if partial else ""),
             "| physics | psi0 [deg] | e_x recorded [cm] | e_x now [cm] | e_b1 recorded [deg] | e_b1 now [deg] | crashes recorded | crashes now |",
             "|---|---|---|---|---|---|---|---|"]
    for p in chosen:
        for old, new in zip(recorded[p], now[p]):
            old = _subset(old, n) if partial else old
            lines.append(f"| {p} | {new['yaw0_deg']:.0f} | {old['ex_cm']:.4f} | {new['ex_cm']:.4f} | {old['eb1_deg']:.4f} | {new['eb1_deg']:.4f} "
                         f"| {old['crashes']}/{n} | {new['crashes']}/{n} |")
    lines += [f"  MISMATCH {p}" for p in problems] or [f"  match (every value within {TOLERANCE})"]
    return not problems, "\n".join(lines)


def recompute(folder: Path = FOLDER, n_starts: int | None = None, physics: list[str] | None = None) -> bool:
    """Recompute every agent under ``folder`` (:func:`recompute_entry`), printing each report; whether all match.

    :param folder: a trained-agents folder. :param n_starts: as :func:`recompute_entry`'s. :param physics: likewise.
    """
    if not Path(folder).is_dir():
        raise ShipError(f"{folder} is not a folder of trained agents")
    found = entries(folder)
    if not found:
        print(f"no shipped agents under {folder} (no <algo>/<env>_<id>/{MANIFEST})")
    ok = True
    for entry in found:
        match, report = recompute_entry(entry, n_starts, physics)
        print(report)
        ok &= match
    return ok


def main(argv: list[str] | None = None) -> int:
    """``python -m sb3_quadmarl.trained_agents ship|recompute ...``; returns the exit status (1 for a
    recompute that does not match, 2 for an error).

    :param argv: command-line arguments, without the program name (default: ``sys.argv[1:]``).
    """
    parser = argparse.ArgumentParser(prog="python -m sb3_quadmarl.trained_agents", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    commands = parser.add_subparsers(dest="command", required=True)
    ship_cmd = commands.add_parser("ship", help="make a trained-agents entry from a finished run")
    ship_cmd.add_argument("run_dir", type=Path, help="the run folder (logs/<algo>/<env>_<id>, or a reproduce.py run with result.json)")
    ship_cmd.add_argument("folder", type=Path, nargs="?", default=FOLDER, help="the trained-agents folder (default: trained_agents)")
    ship_cmd.add_argument("--algo", choices=sorted(zoo.OUR_ALGOS), default=None, help="the run's algorithm (default: its args.yml's)")
    ship_cmd.add_argument("--env", choices=sorted(zoo.TASK_OF_ENV), default=None, help="the run's env (default: its args.yml's)")
    ship_cmd.add_argument("--id", type=int, default=None, help="the entry's id (default: the next free one); an existing one is refused")
    ship_cmd.add_argument("--model", choices=sorted(MODELS), default="final", help="which of the run's models (default: its final one)")
    ship_cmd.add_argument("--full", action="store_true", help="ship the full save (critics, optimizer state: trains on with train.py -i)")
    ship_cmd.add_argument("--n-starts", type=int, default=None, help="protocol starts per psi0, for a run without result.json (default: 100)")
    ship_cmd.add_argument("--yaw0", type=float, nargs="+", default=None, help="initial heading errors [deg], likewise (default: 30 150)")
    ship_cmd.add_argument("--physics", nargs="+", choices=["ode", "pybullet"], default=None, help="physics, likewise (default: ode pybullet)")
    again = commands.add_parser("recompute", help="fly the shipped agents again and compare with their recorded numbers")
    again.add_argument("folder", type=Path, nargs="?", default=FOLDER, help="the trained-agents folder (default: trained_agents)")
    again.add_argument("--n-starts", type=int, default=None, help="fly the first N starts of each psi0, compared start by start (default: all)")
    again.add_argument("--physics", nargs="+", choices=["ode", "pybullet"], default=None,
                       help="physics to fly (default: the recorded ones; with --n-starts, ode only)")
    args = parser.parse_args(argv)
    try:
        if args.command == "recompute":
            return 0 if recompute(args.folder, args.n_starts, args.physics) else 1
        given = {key: value for key, value in (("protocol_starts", args.n_starts), ("yaw0_deg", args.yaw0), ("physics", args.physics)) if value is not None}
        ship(args.run_dir, args.folder, args.algo, args.env, args.id, args.model, args.full, given)
    except ShipError as exc:
        print(f"trained_agents: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
