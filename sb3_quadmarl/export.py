"""Export a trained model's actors for deployment.

    python -m sb3_quadmarl.export logs/matd3/QuadrotorMARL-v0_1 --format onnx -o deploy/ctde
    python -m sb3_quadmarl.export model.zip --env QuadrotorSARL-v0 --format torchscript -o deploy/sarl

Writes one file per agent mapping its observation (float32, (batch, obs_dim)) to its action in
physical units, observation_builder.py (measured state -> observations, numpy alone) and
manifest.json (layout, scales, action map, agents, model config, code version) into a new folder.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import yaml

from sb3_quadmarl.deploy.actors import ExportError
from sb3_quadmarl.deploy.exporter import export
from sb3_quadmarl.deploy.sources import algorithm_classes, load_source
from sb3_quadmarl.deploy.writers import FORMATS


def parse_env_kwargs(items: list[str]) -> dict[str, Any]:
    """``key:value`` pairs (values read as YAML: numbers, booleans, ``{a: 1}``) to a dict.

    :param items: the pairs from the command line.
    """
    out = {}
    for item in items:
        key, sep, value = item.partition(":")
        if not sep or not key:
            raise ExportError(f"--env-kwargs takes key:value pairs, got {item!r}")
        out[key] = yaml.safe_load(value)
    return out


def main(argv: list[str] | None = None) -> int:
    """``python -m sb3_quadmarl.export ...``; returns the exit status (2 for an export error).

    :param argv: command-line arguments, without the program name (default: ``sys.argv[1:]``).
    """
    parser = argparse.ArgumentParser(prog="python -m sb3_quadmarl.export", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("model", type=Path, help="a model .zip or a zoo run folder (logs/<algo>/<env>_<id>)")
    parser.add_argument("--format", choices=FORMATS, default="torchscript", help="file format of the actors")
    parser.add_argument("-o", "--output", type=Path, required=True, help="folder to create (must not exist)")
    parser.add_argument("--algo", choices=sorted(algorithm_classes()), default=None, help="algorithm of the model (default: the run's, else read from the .zip)")
    parser.add_argument("--env", default=None, help="env id the model was trained in (default: the run's; required for a bare .zip)")
    parser.add_argument("--env-kwargs", nargs="+", default=[], metavar="KEY:VALUE", help="env options it was trained with (override the run's)")
    parser.add_argument("--load-best", action="store_true", help="in a run folder, export best_model.zip instead of the final model")
    args = parser.parse_args(argv)
    try:
        if args.output.exists():  # before loading anything
            raise ExportError(f"output path {args.output} exists; remove it or choose another (export never overwrites)")
        source = load_source(args.model, args.algo, args.env, parse_env_kwargs(args.env_kwargs), best=args.load_best)
        manifest_path = export(source, args.format, args.output)
    except ExportError as exc:
        print(f"export: error: {exc}", file=sys.stderr)
        return 2
    manifest = json.loads(manifest_path.read_text())
    print(f"exported {source.algo} ({source.model_path}) on {source.env_id} as {args.format} to {args.output}/")
    for agent in manifest["agents"]:
        units = ", ".join(f"{c['name']} [{c['unit']}]" for c in agent["action"]["components"])
        print(f"  {agent['file']}: {agent['name']} obs ({agent['input']['shape'][1]},) -> {units}")
    print("  observation_builder.py, manifest.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
