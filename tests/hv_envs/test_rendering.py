"""The strip chart of ``render_mode="rgb_array"``: incremental, fast, and showing measured beside true."""

import time

import gymnasium as gym
import numpy as np
import pytest

import hv_envs  # noqa: F401

pytest.importorskip("matplotlib")


def _frames(scenario, steps, **kwargs):
    env = gym.make("HypersonicSensorFault-v0", scenario=scenario, render_mode="rgb_array", **kwargs)
    env.reset(seed=0)
    frames = []
    for _ in range(steps):
        env.step(np.zeros(2, dtype=np.float32))
        frames.append(env.render())
    return env, frames


def _chart(env):
    from hv_envs.rendering import StripChart

    base = env.unwrapped
    return StripChart(base.vehicle, base.trim_point, base.scenario)


def test_frames_are_images_that_change_as_the_episode_goes():
    _, frames = _frames("nominal", 3, episode_s=10.0)
    assert all(f.dtype == np.uint8 and f.shape == (384, 512, 3) for f in frames)
    env = gym.make("HypersonicSensorFault-v0", render_mode="rgb_array", episode_s=10.0)
    env.reset(seed=0)
    first = env.render().copy()
    for _ in range(40):
        env.step(np.array([0.5, -0.5], dtype=np.float32))
    assert np.any(env.render() != first)


def test_the_measured_signal_is_drawn_beside_the_true_one():
    """A sensor bias on h: the measured line sits 300 ft from the true one, and the frame shows it."""
    env = gym.make("HypersonicSensorFault-v0", render_mode="rgb_array")
    env.reset(seed=0)
    base = env.unwrapped
    x = base.trim_point.x.copy()
    biased = x.copy()
    biased[base.vehicle.output_states[0]] += 300.0
    same, offset = _chart(env), _chart(env)
    for t in np.arange(0.0, 50.0, 0.05):
        same.append(t, x, x, np.zeros(2), base.trim_point.u)
        offset.append(t, x, biased, np.zeros(2), base.trim_point.u)
    assert np.any(same.frame() != offset.frame())
    lines = {line.get_label(): line for line in offset.figure.axes[0].get_lines()}
    np.testing.assert_allclose(lines["measured (sensors)"].get_ydata(), 300.0)
    np.testing.assert_allclose(lines["true"].get_ydata(), 0.0)
    assert offset.figure.axes[0].get_ylim()[1] > 300.0  # the y-axis grew to show it


def test_fault_onset_has_its_own_colour_in_the_legend():
    import matplotlib
    from matplotlib.colors import to_hex

    from hv_envs.rendering import FAULT_ONSET_COLOR

    cycle = [to_hex(c) for c in matplotlib.colormaps["tab10"].colors]
    cycle += [to_hex(c) for c in matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]]
    assert to_hex(FAULT_ONSET_COLOR) not in cycle
    env = gym.make("HypersonicSensorFault-v0", scenario="sensor_bias_h_medium", render_mode="rgb_array")
    env.reset(seed=0)
    (legend,) = _chart(env).figure.legends
    texts = [t.get_text() for t in legend.get_texts()]
    assert "fault onset" in texts and "measured (sensors)" in texts and "true" in texts
    (nominal_legend,) = _chart(gym.make("HypersonicSensorFault-v0", scenario="nominal")).figure.legends
    assert "fault onset" not in [t.get_text() for t in nominal_legend.get_texts()]


def test_rendering_is_fast_enough_for_video():
    """>= 50 frames/s is the goal on an idle core; the test allows a busy CI machine a factor 2.5."""
    env = gym.make("HypersonicSensorFault-v0", scenario="sensor_bias_h_medium", render_mode="rgb_array")
    env.reset(seed=0)
    env.render()
    action = np.zeros(2, dtype=np.float32)
    spent = 0.0
    for _ in range(100):
        env.step(action)
        start = time.perf_counter()
        env.render()
        spent += time.perf_counter() - start
    assert 100 / spent > 20.0, f"{100 / spent:.1f} frames/s"
