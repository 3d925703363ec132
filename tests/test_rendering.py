"""render_mode: rgb_array frames that show the vehicle, its axes, the goal and the heading; human mode."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.wrappers import RecordVideo

from sb3_quadmarl.dynamics import rotation_from_euler
from sb3_quadmarl.envs.rendering import AXIS_COLORS, CRASH, FRONT_ROTOR, HEADING, has_display


def _pixels_of(frame: np.ndarray, color, scene_only: bool = True) -> np.ndarray:
    """(row, col) of the pixels within a small distance of ``color``; by default only in the
    scene, between the text line at the top and the colour legend at the bottom."""
    top, bottom = (40, frame.shape[0] - 30) if scene_only else (0, frame.shape[0])
    return np.argwhere(np.abs(frame[top:bottom].astype(int) - np.array(color)).sum(axis=-1) < 40)


def _start(env, yaw=0.0, x=(0.0, 0.0, 0.0), goal_b1=(1.0, 0.0, 0.0), tilt=0.0):
    state = {"x": np.array(x), "R": rotation_from_euler(tilt, 0.0, yaw)}
    obs, _ = env.reset(seed=0, options={"state": state, "goal": {"b1": np.array(goal_b1)}})
    return env.render()


@pytest.fixture
def env():
    env = gym.make("QuadrotorMARL-v0", render_mode="rgb_array")
    yield env
    env.close()


def test_rgb_array_frame_is_an_image_at_the_control_rate(env):
    frame = _start(env)
    assert frame.dtype == np.uint8 and frame.shape == (400, 400, 3)
    assert env.metadata["render_fps"] == 200 and "rgb_array" in env.metadata["render_modes"]
    assert frame.std() > 5  # something drawn on the background


def test_frame_shows_the_vehicle_moving_and_turning(env):
    still = _start(env)
    moved = _start(env, x=(0.4, 0.0, 0.0))
    turned = _start(env, yaw=np.pi / 2)
    body = lambda f: _pixels_of(f, FRONT_ROTOR).mean(axis=0)  # the red front rotor disc (and b1)
    assert np.linalg.norm(body(moved) - body(still)) > 10
    assert np.linalg.norm(body(turned) - body(still)) > 5
    for color in AXIS_COLORS:  # b1, b2, b3 all drawn
        assert len(_pixels_of(still, color)) > 20


def test_frame_shows_the_commanded_heading(env):
    east = _pixels_of(_start(env, goal_b1=(1.0, 0.0, 0.0)), HEADING).mean(axis=0)
    north = _pixels_of(_start(env, goal_b1=(0.0, 1.0, 0.0)), HEADING).mean(axis=0)
    assert np.linalg.norm(east - north) > 10  # the orange b1d arrow turns with the goal


def test_frame_says_when_the_vehicle_crashed(env):
    _start(env, x=(0.95, 0.0, 0.0))
    before = len(_pixels_of(env.render(), CRASH, scene_only=False))
    for _ in range(200):
        _, _, terminated, _, _ = env.step(np.array([1.0, 1.0, 0.0, 0.0, 0.0], dtype=np.float32))
        if terminated:
            break
    assert terminated
    assert len(_pixels_of(env.render(), CRASH, scene_only=False)) > before + 50


def test_render_modes_are_checked():
    with pytest.raises(ValueError, match="render_mode"):
        gym.make("QuadrotorSARL-v0", render_mode="ascii")
    env = gym.make("QuadrotorSARL-v0", render_mode=None)
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render mode"):
        assert env.unwrapped.render() is None


@pytest.mark.skipif(has_display(), reason="checks the headless fallback")
def test_human_mode_without_a_display_warns_and_flies():
    with pytest.warns(UserWarning, match="no display"):
        env = gym.make("QuadrotorSARL-v0", render_mode="human")
    env.reset(seed=0)
    _, reward, *_ = env.step(env.action_space.sample())
    assert env.render() is None and np.isfinite(reward)


def test_gymnasium_record_video_writes_a_clip(tmp_path, env):
    recorder = RecordVideo(env, str(tmp_path), episode_trigger=lambda _: True, disable_logger=True)
    recorder.reset(seed=0, options={"state": {"x": np.array([0.2, 0.0, 0.0])}})  # at rest, 20 cm off the goal
    hover = env.unwrapped.nominal_action.astype(np.float32)
    for _ in range(40):
        assert not recorder.step(hover)[2]
    recorder.close()
    videos = list(tmp_path.glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 2000
