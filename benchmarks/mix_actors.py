"""Fly a MATD3 run's agents taken from different model files of the same run, on the full protocol.

A run whose final actor is an average (``ActorAveragingCallback``) keeps its last raw actor as
``final_raw_model.zip``. This builds the joint policy whose translation agent comes from one file
and whose yaw agent from another (each agent's own network, as deployed), and flies it through the
run's own protocol (``result.json``'s evaluation settings and env options), so the two agents'
share of what the average changed is measured without training anything:

    python benchmarks/mix_actors.py R/<arm>/ctde_seed0 --agents final final_raw --json out.json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch as th
from steady_state import MODELS, load_run
from stable_baselines3.common.base_class import BaseAlgorithm

from sb3_quadmarl.experiments.plan import Evaluation
from sb3_quadmarl.experiments.runs import RESULT, evaluate_policy_protocol


def mixed_model(run_dir: Path, agents: list[str]) -> BaseAlgorithm:
    """The run's model of ``agents[0]`` with agent i's actor replaced by that of ``agents[i]``'s model
    (each read by steady_state.py's ``load_run``)."""
    model = load_run(run_dir, agents[0]).model
    n_agents = len(getattr(model.actor, "agents", ()))
    if not n_agents:
        raise ValueError(f"{run_dir.name} is not a multi-agent (MATD3) run: its actor is a {type(model.actor).__name__}")
    if len(agents) != n_agents:
        raise ValueError(f"{run_dir.name} has {n_agents} agents, got {len(agents)} model names: {agents}")
    for i, which in enumerate(agents[1:], start=1):
        donor = load_run(run_dir, which).model
        with th.no_grad():
            model.actor.agent_network(i).load_state_dict(donor.actor.agent_network(i).state_dict())
    return model


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--agents", nargs="+", choices=MODELS, required=True, help="model of each agent, in the env's agent order")
    parser.add_argument("--json", type=Path, help="write the protocol's rows here")
    args = parser.parse_args()
    result = json.loads((args.run_dir / RESULT).read_text())
    ev = Evaluation(**{k: tuple(v) if isinstance(v, list) else v for k, v in result["evaluation"].items()})
    model = mixed_model(args.run_dir, args.agents)
    rows, _ = evaluate_policy_protocol(model, "marl", ev, result["hyperparams"].get("env_kwargs") or {})
    for physics, per_yaw in rows.items():
        for r in per_yaw:
            print(f"{physics:9s} psi0 {r['yaw0_deg']:5.0f}  e_x {r['ex_cm']:6.2f} cm  e_b1 {r['eb1_deg']:6.2f} deg  crashes {r['crashes']}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"run": str(args.run_dir), "agents": args.agents, "protocol": rows}, indent=1))


if __name__ == "__main__":
    main()
