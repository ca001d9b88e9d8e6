"""Frames per second of ``render_mode="rgb_array"`` (the strip chart), rendering after every step.

Only ``render()`` is timed (not ``step``). The episode flies the LQR baseline on a sensor-bias
scenario, so the chart shows a measured signal apart from the true one and a fault onset. In
the same run, the same chart redrawn whole each frame (what rendering did before the blitting
``StripChart``) gives the in-process ratio.

    python benchmarks/render_fps.py [--frames N] [--env ID] [--scenario NAME] [--save frame.png]
"""

import argparse
import time

import gymnasium as gym
import numpy as np

import hv_envs  # noqa: F401
from hv_envs.rendering import StripChart
from train.leaderboard.registry import build_policy


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=300, help="frames to render (one per step)")
    parser.add_argument("--redraw-frames", type=int, default=30, help="frames of the full-redraw baseline")
    parser.add_argument("--env", default="HypersonicSensorFault-v0", help="env id")
    parser.add_argument("--scenario", default="sensor_bias_h_medium", help="scenario")
    parser.add_argument("--save", default=None, help="write the last frame to this PNG")
    args = parser.parse_args()
    env = gym.make(args.env, scenario=args.scenario, observation="full", render_mode="rgb_array")
    policy = build_policy("lqr_integral", env)
    obs, info = env.reset(seed=0)
    base = env.unwrapped
    redrawn = StripChart(base.vehicle, base.trim_point, base.scenario)
    rendered = redraw = 0.0
    frame = None
    for i in range(args.frames):
        obs, _, terminated, truncated, info = env.step(policy.predict(obs)[0])
        start = time.perf_counter()
        frame = env.render()
        rendered += time.perf_counter() - start
        # observation="full": info["measurement"] is the whole measured state
        redrawn.append(info["time_s"], info["state"], info["measurement"], info["reference"], info["u_applied"])
        if i >= args.frames - args.redraw_frames:
            start = time.perf_counter()
            redrawn.figure.canvas.draw()
            np.asarray(redrawn.figure.canvas.buffer_rgba())[..., :3].copy()
            redraw += time.perf_counter() - start
        if terminated or truncated:
            break
    fps, redraw_fps = args.frames / rendered, args.redraw_frames / redraw
    print(
        f"{args.env} {args.scenario}: {args.frames} frames of shape {frame.shape} {frame.dtype}: "
        f"{fps:.1f} frames/s (render only); the same chart redrawn whole: {redraw_fps:.1f} frames/s "
        f"(ratio {fps / redraw_fps:.1f})"
    )
    if args.save:
        import matplotlib.pyplot as plt

        plt.imsave(args.save, np.asarray(frame))


if __name__ == "__main__":
    main()
