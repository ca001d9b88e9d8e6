"""Registry-driven helpers shared by the tests."""

import gymnasium as gym

import hv_envs  # noqa: F401  (registers the ids)

#: Every id whose entry point lives in hv_envs, taken from the live registry.
ALL_ENV_IDS = sorted(
    env_id
    for env_id, spec in gym.registry.items()
    if isinstance(spec.entry_point, str) and spec.entry_point.startswith("hv_envs.")
)


def rollout(env, actions, seed, options=None):
    """Observations, rewards and info states of a rollout with fixed actions."""
    obs, info = env.reset(seed=seed, options=options)
    out = [(obs.copy(), 0.0, info["state"].copy())]
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        out.append((obs.copy(), reward, info["state"].copy()))
        if terminated or truncated:
            break
    return out


class TrueStateLQR:
    """Test helper: LQR on the TRUE state (from ``info``), to keep the unstable airframe near trim.

    Not a baseline (it reads the ground truth): it only lets fault tests run for many steps.
    """

    def __init__(self, env):
        import numpy as np
        from scipy.linalg import solve_continuous_are

        base = env.unwrapped
        lm = base.linear_model
        n = lm.A.shape[0]
        sx = np.asarray(base.vehicle.state_scales)
        su = base.action_half_range
        a = lm.A * sx[None, :] / sx[:, None]
        b = lm.B * su[None, :] / sx[:, None]
        p = solve_continuous_are(a, b, np.eye(n), np.eye(b.shape[1]))
        self.k = np.linalg.solve(np.eye(b.shape[1]), b.T @ p)
        self.sx, self.trim = sx, base.trim_point.x

    def __call__(self, info, extra=None):
        import numpy as np

        a = -self.k @ ((info["state"] - self.trim) / self.sx)
        if extra is not None:
            a = a + extra
        return np.clip(a, -1, 1).astype(np.float32)
