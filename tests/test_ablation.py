"""The recipe ablation: arms in a plan, the protocol-selected model, and the table of arms."""

from __future__ import annotations

import json
import re

import gymnasium as gym
import numpy as np
import pytest
import torch as th

import sb3_quadmarl  # noqa: F401
from sb3_quadmarl import MATD3
from sb3_quadmarl.callbacks import BEST_PROTOCOL_INFO, BEST_PROTOCOL_MODEL, ProtocolEvalCallback, protocol_score
from sb3_quadmarl.evaluation.protocol import ProtocolConfig, ProtocolRow, protocol_starts
from sb3_quadmarl.experiments.ablation import ablation_rows, markdown_ablation
from sb3_quadmarl.experiments.plan import PLAN_FILE, load_plan
from sb3_quadmarl.zoo import CONFIG_DIR, ConfigError

ABLATION = CONFIG_DIR / "ablation.yml"


def _row(yaw0: float, ex_final: float | None, crashes: int = 0) -> ProtocolRow:
    return ProtocolRow(yaw0_deg=yaw0, ex_cm=2 * (ex_final or 0), eb1_deg=1.0, crashes=crashes, n_starts=10, smoothness=0.0,
                       thrust_rate_N=0.0, ex_final_cm=ex_final, eb1_final_deg=0.5)


def test_protocol_score_is_the_final_error_and_refuses_any_crash():
    assert protocol_score([_row(30, 4.0), _row(150, 6.0)]) == pytest.approx(5.0)
    assert protocol_score([_row(30, 4.0), _row(150, 6.0, crashes=1)]) is None
    assert protocol_score([_row(30, None, crashes=10)]) is None


def _hovering_model(offset: float = 0.0) -> MATD3:
    """A CTDE model whose actors command the nominal action (hover, no torque) plus ``offset``
    on tau_1, whatever they see: from rest and level it holds its start, or drifts with an offset."""
    model = MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), seed=0, learning_starts=10**6, policy_kwargs=dict(critic_net_arch=[16, 16]))
    target = np.array(model.nominal_action_scaled, dtype=np.float64)
    target[1] += offset
    with th.no_grad():
        for net, (lo, hi) in zip(model.actor.agents, model.policy.action_slices):
            last = [m for m in net if isinstance(m, th.nn.Linear)][-1]
            last.weight.zero_()
            last.bias.copy_(th.as_tensor(np.arctanh(target[lo:hi]), dtype=th.float32))
    model.actor_target.load_state_dict(model.actor.state_dict())
    return model


def test_the_callback_keeps_the_model_with_the_lowest_final_error_and_resumes_its_selection(tmp_path):
    cb_kwargs = dict(eval_freq=50, n_starts=3, yaw0_deg=(30.0,), duration_s=0.5, best_model_save_path=str(tmp_path))
    model = _hovering_model()
    model.learn(50, callback=ProtocolEvalCallback(**cb_kwargs))  # warm-up only: the actors do not change
    info = json.loads((tmp_path / BEST_PROTOCOL_INFO).read_text())
    starts = protocol_starts(ProtocolConfig(n_starts=3), 30.0)
    held = 100.0 * np.mean([np.linalg.norm(s["state"]["x"]) for s in starts])  # hovering: it stays where it started
    assert info["num_timesteps"] == 50 and info["score"] == pytest.approx(held, rel=1e-3)
    kept = MATD3.load(tmp_path / BEST_PROTOCOL_MODEL)
    obs = np.zeros((1, kept.observation_space.shape[0]), dtype=np.float32)
    assert np.allclose(kept.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])

    drifting = _hovering_model(offset=0.05)  # a steady roll torque: it ends further away, without a crash
    fresh = ProtocolEvalCallback(**cb_kwargs)  # a resumed run: the selection continues from the file
    drifting.learn(50, callback=fresh)
    assert fresh.best_score == pytest.approx(held, rel=1e-3)
    assert json.loads((tmp_path / BEST_PROTOCOL_INFO).read_text()) == info  # not replaced by a worse model


def test_arms_expand_into_runs_with_their_overrides_in_order():
    plan = load_plan("precision", ABLATION, methods=["ctde"], hyperparams={"gamma": 0.995})
    arms = [a.name for a in plan.arms]
    assert len(arms) >= 2 and len(plan.runs) == len(arms) * 3  # every arm x the budget's three seeds
    assert [r.name for r in plan.runs[: len(arms)]] == [f"{a}/ctde_seed0" for a in arms]  # seed-major: every arm early
    for run in plan.runs:
        assert run.hyperparams["mixed_precision"] is False and run.hyperparams["gamma"] == 0.995  # budget, then the command line
    kxabs = next(r for r in plan.runs if r.arm == "released_sched_kxabs3")
    assert kxabs.hyperparams["env_kwargs"]["k_x_abs"] == 3.0 and kxabs.hyperparams["noise_decay_steps"] == 5_000_000
    assert plan.evaluation == load_plan("quick").evaluation  # the reproduction's methods and evaluation
    assert all(a.description for a in plan.arms)
    assert load_plan("quick").arms == [] and load_plan("quick").runs[0].name == "ctde_seed0"  # no arms: as before
    half = load_plan("precision_150k", ABLATION, methods=["ctde"], hyperparams={"gamma": 0.995})
    assert [(r.name, r.n_timesteps) for r in half.runs] == [(r.name, 150_000) for r in plan.runs]  # the same runs, half the steps
    assert [r.hyperparams for r in half.runs] == [{**r.hyperparams, "buffer_size": 150_000} for r in plan.runs]


def test_bad_arms_are_refused(tmp_path):
    with pytest.raises(ConfigError, match="unknown arm 'fp64'"):
        load_plan("precision", ABLATION, arms=["fp64"])
    bad = tmp_path / "plan.yml"
    bad.write_text("budgets: {b: {n_timesteps: 10, seeds: [0]}}\narms: {a: {hyperparms: {}}}\n")
    with pytest.raises(ConfigError, match=r"arms.a: unknown key\(s\) \['hyperparms'\]"):
        load_plan("b", bad)
    bad.write_text("budgets: {b: {n_timesteps: 10, seeds: [0]}}\narms: {'../x': {}}\n")
    with pytest.raises(ConfigError, match="names a folder"):
        load_plan("b", bad)
    assert PLAN_FILE != ABLATION


def _result(arm: str, seed: int, final: float, best: float, crashes: int = 0, cpu_s: float | None = None) -> dict:
    def rows(ex):
        return {p: [{"yaw0_deg": y, "ex_cm": ex, "eb1_deg": ex / 2, "crashes": crashes, "n_starts": 100} for y in (30.0, 150.0)] for p in ("ode", "pybullet")}
    return {"arm": arm, "method": "ctde", "seed": seed, "train_steps": 300_000, "wall_s": 1800.0 * (seed + 1), "cpu_s": cpu_s,
            "protocol": {"final": rows(final), "best_protocol": rows(best)}, "best_protocol_step": 100_000}


def test_the_ablation_table_gives_mean_sd_and_flags_collapsed_seeds():
    results = [_result("a", 0, 5.0, 4.5, cpu_s=1500.0), _result("a", 1, 7.0, 4.0, crashes=1, cpu_s=3000.0),
               _result("b", 0, 30.0, 20.0), _result("b", 1, 30.0, 20.0, cpu_s=900.0)]
    rows = {r["arm"]: r for r in ablation_rows(results)}
    a = rows["a"]
    assert a["seeds"] == [0, 1] and a["final"]["ex_cm_ode_30"]["mean"] == pytest.approx(6.0)
    assert a["final"]["ex_cm_ode_30"]["sd"] == pytest.approx(np.std([5.0, 7.0], ddof=1))
    assert a["final"]["crashes"] == [0, 4]  # summed over the four conditions
    assert a["collapsed_seeds"] == [1]  # 7.0 > 1.25 * 4.0; seed 0's 5.0 <= 1.25 * 4.5
    assert a["wall_h"]["mean"] == pytest.approx(0.75) and a["cpu_h"]["mean"] == pytest.approx(0.625)
    assert rows["b"]["cpu_h"] == {"mean": None, "sd": None, "per_seed": [None, 0.25]}  # no mean of a subset of seeds
    assert rows["b"]["collapsed_seeds"] == [0, 1] and rows["b"]["final"]["ex_cm_ode_30"]["sd"] == 0.0
    md = markdown_ablation(list(rows.values()), command="python benchmarks/reproduce.py --plan x")
    assert "| a | CTDE | 2 | 6.00 ± 1.41 |" in md and "| b | CTDE | 2 | 30.00 ± 0.00 |" in md and "python benchmarks/reproduce.py --plan x" in md
    assert md.splitlines()[2].endswith("| 1 | 0.75 ± 0.35 | 0.62 ± 0.29 |") and md.splitlines()[3].endswith("| 2 | 0.75 ± 0.35 | – |")


def test_a_budget_or_an_arm_trains_a_named_recipe_of_config_files(tmp_path):
    plan_file = tmp_path / "plan.yml"
    plan_file.write_text(
        "recipes: {mine: {ctde: matd3_dtde.yml}}\n"  # any zoo config file per method
        "budgets: {b: {n_timesteps: 10, seeds: [0], recipe: mine}, p: {n_timesteps: 10, seeds: [0]}}\n"
        "arms: {a: {}, back: {recipe: paper}}\n"
    )
    plan = load_plan("b", plan_file, methods=["ctde"])
    by_arm = {r.arm: r for r in plan.runs}
    assert by_arm["a"].recipe == "mine" and by_arm["a"].method.conf_path == CONFIG_DIR / "matd3_dtde.yml"
    assert by_arm["back"].recipe == "paper" and by_arm["back"].method.conf_path == CONFIG_DIR / "matd3.yml"
    assert {r.recipe for r in load_plan("p", plan_file, methods=["ctde"]).runs} == {"paper"}
    with pytest.raises(ConfigError, match="recipe 'mine' has no config for method 'sarl'"):
        load_plan("b", plan_file, methods=["sarl"])
    plan_file.write_text("recipes: {mine: {ctde: nowhere.yml}}\nbudgets: {b: {n_timesteps: 10, seeds: [0]}}\n")
    with pytest.raises(ConfigError, match="nowhere.yml does not exist"):
        load_plan("b", plan_file)
    plan_file.write_text("budgets: {b: {n_timesteps: 10, seeds: [0], recipe: fast}}\n")
    with pytest.raises(ConfigError, match="unknown recipe 'fast'"):
        load_plan("b", plan_file)


RECIPES = [  # (reproduce.yml budget and recipe, its zoo config, the ablation budget and arm it was measured as, steps)
    ("precise", "matd3_precise.yml", "precision", "w128_yaw_si_anneal1e4_avg_sym_mb05_zoom_kxabs3", 300_000),
    ("precise_150k", "matd3_precise_150k.yml", "precision_150k", "w128_yaw_si_anneal1e4_avg_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_kxabs3", 150_000),
    ("precise_150k_raw", "matd3_precise_150k_raw.yml", "precision_150k", "w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_kxabs3", 150_000),
    ("precise_150k_pretanh", "matd3_precise_150k_pretanh.yml", "precision_150k", "w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyawpre_a1_lm0yaw_kxabs3",
     150_000),
    ("precise_300k", "matd3_precise_300k.yml", "precision", "w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_avg75tr_kxabs3", 300_000),
    ("precise_150k_g97yaw", "matd3_precise_150k_g97yaw.yml", "precision_150k", "w128_yaw_si_anneal1e4_sym_mb05_zoom_n3_qoff90_eqyaw_a1_lm0yaw_g97yaw_kxabs3",
     150_000),
]


@pytest.mark.parametrize("recipe, conf, ablation_budget, arm_name, steps", RECIPES)
def test_each_recipe_is_the_arm_that_was_measured(recipe, conf, ablation_budget, arm_name, steps):
    from sb3_quadmarl.experiments.runs import run_hyperparams

    (ours_spec,) = load_plan(recipe, methods=["ctde"], seeds=[0]).runs
    (arm,) = load_plan(ablation_budget, ABLATION, methods=["ctde"], seeds=[0], arms=[arm_name]).runs
    assert ours_spec.recipe == recipe and ours_spec.method.conf_path.name == conf
    ours, measured = run_hyperparams(ours_spec), run_hyperparams(arm)
    defaults = {"mixed_precision": False}  # the ablation budget sets it; the recipe leaves the default
    for key in (set(ours) | set(measured)) - {"n_timesteps"}:  # the budget sets the steps of both
        assert ours.get(key, defaults.get(key)) == measured.get(key, defaults.get(key)), key
    assert ours_spec.n_timesteps == arm.n_timesteps == steps


def _without_agents(entry: dict) -> dict:
    """A zoo callback entry {class path: kwargs} without ActorAveragingCallback's MATD3-only ``agents``."""
    return {name: {k: v for k, v in kwargs.items() if k != "agents"} for name, kwargs in entry.items()}


@pytest.mark.parametrize("recipe", [r[0] for r in RECIPES])
def test_the_schemes_of_a_recipe_differ_only_where_the_paper_compares_them(recipe):
    """DTDE's recipe is CTDE's with decentralized critics; SARL's shares every line that has a
    single-agent form (the per-agent CAPS weights, the mirror terms and the equivariant actor have none)."""
    from sb3_quadmarl.experiments.runs import run_hyperparams

    ctde, dtde, sarl = (run_hyperparams(spec) for spec in load_plan(recipe, seeds=[0]).runs)
    assert (ctde["mode"], dtde["mode"]) == ("ctde", "dtde")
    assert {k for k in set(ctde) | set(dtde) if ctde.get(k) != dtde.get(k)} == {"mode"}
    equivariant = {"equivariant_actor", "equivariant_average"}
    multi_agent_only = {"mode", "lambda_t", "lambda_s", "lambda_m", "lambda_sym", "mirror_batch", "policy_kwargs"} | equivariant
    if ctde.get("callback") != sarl.get("callback"):  # MATD3 may average some agents' actors; SARL averages its one actor
        assert [_without_agents(entry) for entry in ctde["callback"]] == sarl["callback"]
        multi_agent_only = multi_agent_only | {"callback"}
    if "agent_gamma" in ctde:  # one discount per agent; SARL's one agent keeps the translation agent's
        assert ctde["agent_gamma"][0] == ctde["gamma"] == sarl["gamma"]
        multi_agent_only = multi_agent_only | {"agent_gamma"}
    assert {k for k in set(ctde) | set(sarl) if ctde.get(k) != sarl.get(k)} <= multi_agent_only
    assert {k for k in set(ctde) | set(sarl) if ctde.get(k) != sarl.get(k)} >= multi_agent_only - equivariant
    assert "qf=[128, 128]" in sarl["policy_kwargs"] and "critic_net_arch=[128, 128]" in ctde["policy_kwargs"]
    # SARL's value offset is the translation agent's (MATD3 may give each agent its own)
    assert ("q_offset=90.0" in sarl["policy_kwargs"]) == bool(re.search(r"q_offset=\[?90\.0\b", ctde["policy_kwargs"]))
