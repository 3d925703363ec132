"""The PettingZoo views of QuadrotorMARL-v0: PettingZoo's own API and seed checks, spaces and
rewards taken from the joint env, and MATD3's two actors flying it bit for bit as model.predict
flies the joint env."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch as th

pettingzoo_test = pytest.importorskip("pettingzoo.test")

import sb3_quadmarl  # noqa: E402,F401  (registers the envs)
from sb3_quadmarl import MATD3  # noqa: E402
from sb3_quadmarl.envs import aec_env, parallel_env  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
AGENTS = ["translation", "yaw"]


def _python(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=300)


@pytest.mark.filterwarnings("ignore:.*reset options \\['options'\\]")  # the checkers' probe reset(options={"options": 1})
@pytest.mark.filterwarnings("ignore:We recommend agents to be named", "ignore:Agents have different observation space sizes",
                            "ignore:Observations are different shapes")  # two agents of two sizes, by name: by design
def test_pettingzoo_api_and_seed_tests_pass():
    env = parallel_env(max_episode_steps=300)  # random actions crash or time out well within PettingZoo's 1000 cycles
    pettingzoo_test.parallel_api_test(env, num_cycles=1000)
    pettingzoo_test.api_test(aec_env(max_episode_steps=300), num_cycles=1000)
    pettingzoo_test.parallel_seed_test(lambda: parallel_env(max_episode_steps=300))
    assert env.metadata["name"] == "quadrotor_marl_v0" and env.possible_agents == AGENTS and env.agents == []


def test_agent_spaces_are_slices_of_the_joint_spaces():
    env, joint = parallel_env(), gym.make("QuadrotorMARL-v0").unwrapped
    assert [spec.name for spec in joint.agents] == env.possible_agents
    for spec in joint.agents:
        obs, act = env.observation_space(spec.name), env.action_space(spec.name)
        assert np.array_equal(obs.low, joint.observation_space.low[spec.obs_slice]) and obs.dtype == joint.observation_space.dtype
        assert np.array_equal(act.high, joint.action_space.high[spec.action_slice]) and act.shape == (spec.action_dim,)
    assert env.state_space == joint.observation_space
    assert sum(env.action_space(a).shape[0] for a in AGENTS) == joint.action_space.shape[0]


def test_rewards_ends_and_state_follow_the_joint_env_on_one_seeded_rollout():
    """Both envs seeded alike, random joint actions split per agent, until the joint env crashes:
    each agent's reward is its agent_rewards entry, its observation its slice, its end the joint one."""
    env, joint = parallel_env(), gym.make("QuadrotorMARL-v0")
    specs = joint.unwrapped.agents
    obs, infos = env.reset(seed=5)
    joint_obs, _ = joint.reset(seed=5)
    rng = np.random.default_rng(0)
    for t in range(400):
        action = rng.uniform(-1.0, 1.0, 5).astype(np.float32)
        obs, rewards, terms, truncs, infos = env.step({s.name: action[s.action_slice] for s in specs})
        joint_obs, reward, terminated, truncated, info = joint.step(action)
        assert np.array_equal(env.state(), joint_obs)
        for i, s in enumerate(specs):
            assert np.array_equal(obs[s.name], joint_obs[s.obs_slice])
            assert rewards[s.name] == info["agent_rewards"][i]
            assert terms[s.name] == terminated and truncs[s.name] == truncated
            assert np.array_equal(infos[s.name]["e_x"], info["e_x"])
        assert np.mean(list(rewards.values())) == pytest.approx(reward)
        if terminated:
            break
    assert terminated and env.agents == []  # random thrusts crash
    assert rewards["translation"] != 0.0 and set(rewards) == set(AGENTS)
    with pytest.raises(RuntimeError, match="reset"):
        env.step({a: env.action_space(a).sample() for a in AGENTS})


def test_reset_seed_reproduces_and_options_reach_the_joint_env():
    env = parallel_env()
    first, _ = env.reset(seed=3)
    env.step({a: env.action_space(a).sample() for a in AGENTS})
    again, _ = env.reset(seed=3)
    other, _ = env.reset(seed=4)
    assert all(np.array_equal(first[a], again[a]) for a in AGENTS)
    assert not np.array_equal(first["translation"], other["translation"])
    start = {"state": {"x": [0.1, -0.2, 0.3]}, "goal": {"b1": [0.0, 1.0, 0.0]}, "other": 1}
    with pytest.warns(UserWarning, match=r"\['other'\].*ignored"):
        env.reset(options=start)
    assert np.array_equal(env.joint.unwrapped.state.x, [0.1, -0.2, 0.3]) and np.array_equal(env.joint.unwrapped.goal.b1, [0.0, 1.0, 0.0])
    with pytest.raises(ValueError, match="'yaw'.*shape"):
        env.step({"translation": np.zeros(4), "yaw": np.zeros(2)})
    with pytest.raises(ValueError, match="one action per live agent"):
        env.step({"translation": np.zeros(4)})


def test_matd3_actors_fly_the_parallel_env_as_predict_flies_the_joint_env():
    """A briefly trained MATD3: each agent's own actor on its observation, scaled to its action
    space as SB3's predict does, gives the joint env's observations bit for bit (600 steps, restarts after a crash)."""
    th.set_num_threads(1)
    model = MATD3("MlpPolicy", gym.make("QuadrotorMARL-v0"), learning_starts=100, batch_size=64, seed=0,
                  policy_kwargs={"critic_net_arch": [32, 32]}).learn(300)
    actors = {name: model.actor.agent_network(i) for i, name in enumerate(model.agent_names)}
    assert list(actors) == AGENTS and len({sum(p.numel() for p in a.parameters()) for a in actors.values()}) == 2

    def act(name: str, obs: np.ndarray, space: gym.spaces.Box) -> np.ndarray:
        with th.no_grad():
            tanh = actors[name](th.as_tensor(obs)[None]).numpy()[0]
        return space.low + 0.5 * (tanh + 1.0) * (space.high - space.low)  # SB3's unscale_action

    env, joint = parallel_env(), gym.make("QuadrotorMARL-v0")
    obs, _ = env.reset(seed=11)
    joint_obs, _ = joint.reset(seed=11)
    episodes = 1
    for t in range(600):
        assert np.array_equal(env.state(), joint_obs), f"step {t}"
        obs, rewards, *_ = env.step({a: act(a, obs[a], env.action_space(a)) for a in env.agents})
        joint_obs, _, terminated, truncated, info = joint.step(model.predict(joint_obs, deterministic=True)[0])
        assert [rewards[a] for a in AGENTS] == info["agent_rewards"].tolist()
        if terminated or truncated:
            assert env.agents == []
            obs, _ = env.reset()
            joint_obs, _ = joint.reset()
            episodes += 1
    assert np.array_equal(env.state(), joint_obs)


def test_importing_the_envs_leaves_pettingzoo_out_and_its_absence_names_the_extra():
    out = _python("import sys\nimport sb3_quadmarl, sb3_quadmarl.envs\nfrom sb3_quadmarl.envs import *\nprint('pettingzoo' in sys.modules)")
    assert out.returncode == 0 and out.stdout.strip() == "False", out.stderr[-2000:]
    blocked = _python("import sys\nsys.modules['pettingzoo'] = None\nimport sb3_quadmarl.envs\nsb3_quadmarl.envs.parallel_env()")
    assert blocked.returncode != 0
    assert blocked.stderr.strip().splitlines()[-1] == 'ImportError: the PettingZoo view of QuadrotorMARL-v0 needs pettingzoo: pip install -e ".[marl]"'
