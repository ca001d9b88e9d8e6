"""The numpy actors: SB3's deterministic predict to float32 rounding, and the same bits in any batch."""

import gymnasium as gym
import numpy as np
import pytest

import hv_envs  # noqa: F401
from train.agents.inference import numpy_actor


def _model(algo, **kw):
    import stable_baselines3 as sb3

    env = gym.make("HypersonicSensorFault-v0", scenario="nominal", episode_s=1.0)
    if algo == "recurrent_ppo":
        from sb3_contrib import RecurrentPPO

        return RecurrentPPO("MlpLstmPolicy", env, n_steps=16, batch_size=16, seed=0, device="cpu", **kw)
    cls = {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}[algo]
    return cls("MlpPolicy", env, seed=0, device="cpu", **kw)


@pytest.mark.parametrize(
    ("algo", "kw"),
    [("ppo", {}), ("ppo", {"policy_kwargs": {"activation_fn": __import__("torch").nn.ReLU}}), ("sac", {}),
     ("sac", {"use_sde": True}), ("td3", {}), ("recurrent_ppo", {})],
)  # fmt: skip
def test_the_numpy_actor_is_sb3s_predict_and_independent_of_the_batch(algo, kw):
    model = _model(algo, **kw)
    actor = numpy_actor(model)
    assert actor is not None
    obs = np.random.default_rng(0).normal(0, 2, (7, model.observation_space.shape[0])).astype(np.float32)
    starts = np.ones(7, dtype=bool)
    expected, torch_state = model.predict(obs, episode_start=starts, deterministic=True)
    got, state = actor.predict(obs, episode_start=starts)
    np.testing.assert_allclose(got, expected, atol=2e-6)
    if algo == "recurrent_ppo":  # a second step carries the LSTM state, a restarted row forgets it
        starts = np.array([False] * 6 + [True])
        expected, _ = model.predict(obs, state=torch_state, episode_start=starts, deterministic=True)
        got, state = actor.predict(obs, state=state, episode_start=starts)
        np.testing.assert_allclose(got, expected, atol=2e-6)
    alone = np.concatenate([actor.predict(obs[i : i + 1], episode_start=np.ones(1, bool))[0] for i in range(7)])
    batched = actor.predict(obs, episode_start=np.ones(7, bool))[0]
    assert np.array_equal(alone, batched)
