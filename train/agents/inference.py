"""A trained agent's deterministic action in numpy, row by row: SB3's ``predict``, independent of the batch.

torch's matrix products sum a row in an order that depends on the batch size (a row's action
moves by about 1e-7 when other rows join its batch), so a vehicle flown with others would not
fly the bits it flies alone, and a record would depend on which other episodes shared its
batch. :func:`numpy_actor` rebuilds the actor of an MLP policy (PPO, SAC, TD3, and RecurrentPPO's
LSTM) from its weights and evaluates it with ``einsum``, which sums each row alone, in float32
like torch: the same function of the observation to within float32 rounding (tested against
SB3's ``predict``), and the same bits for a row whatever its batch.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

__all__ = ["NumpyActor", "numpy_actor"]

Layer = Callable[[np.ndarray], np.ndarray]


def _linear(module: Any) -> Layer:
    weight = module.weight.detach().cpu().numpy().astype(np.float32)
    bias = module.bias.detach().cpu().numpy().astype(np.float32) if module.bias is not None else None

    def apply(x: np.ndarray) -> np.ndarray:
        y = np.einsum("ij,nj->ni", weight, x)
        return y + bias if bias is not None else y

    return apply


def _layers(module: Any) -> list[Layer] | None:
    """Numpy functions for a torch module made of Linear, Flatten and the usual activations (None otherwise)."""
    from torch import nn

    if isinstance(module, nn.Sequential):
        out: list[Layer] = []
        for child in module:
            inner = _layers(child)
            if inner is None:
                return None
            out += inner
        return out
    if isinstance(module, nn.Linear):
        return [_linear(module)]
    if isinstance(module, (nn.Flatten, nn.Identity)):
        return [lambda x: x.reshape(len(x), -1)]
    if isinstance(module, nn.Tanh):
        return [np.tanh]
    if isinstance(module, nn.ReLU):
        return [lambda x: np.maximum(x, np.float32(0.0))]
    if isinstance(module, nn.Hardtanh):
        lo, hi = np.float32(module.min_val), np.float32(module.max_val)
        return [lambda x: np.clip(x, lo, hi)]
    if isinstance(module, nn.LeakyReLU):
        slope = np.float32(module.negative_slope)
        return [lambda x: np.where(x > 0, x, slope * x)]
    if isinstance(module, nn.ELU):
        alpha = np.float32(module.alpha)
        return [lambda x: np.where(x > 0, x, alpha * np.expm1(x))]
    extractor = getattr(module, "flatten", None)  # SB3's FlattenExtractor
    if extractor is not None and len(list(module.children())) == 1:
        return _layers(extractor)
    return None


def _chain(layers: list[Layer], x: np.ndarray) -> np.ndarray:
    for layer in layers:
        x = layer(x)
    return x


class _LSTM:
    """One step of torch's ``nn.LSTM`` (gates i, f, g, o) for every row, states ``(layers, N, hidden)``."""

    def __init__(self, lstm: Any) -> None:
        if lstm.bidirectional or lstm.proj_size:
            raise ValueError("only unidirectional LSTMs without projections")
        self.layers = lstm.num_layers
        self.hidden = lstm.hidden_size
        weights = lambda name: getattr(lstm, name).detach().cpu().numpy().astype(np.float32)  # noqa: E731
        self.w_ih = [weights(f"weight_ih_l{k}") for k in range(self.layers)]
        self.w_hh = [weights(f"weight_hh_l{k}") for k in range(self.layers)]
        self.bias = [weights(f"bias_ih_l{k}") + weights(f"bias_hh_l{k}") if lstm.bias else 0 for k in
                     range(self.layers)]  # fmt: skip

    def step(self, x: np.ndarray, h: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        h_out, c_out = np.empty_like(h), np.empty_like(c)
        for k in range(self.layers):
            gates = np.einsum("ij,nj->ni", self.w_ih[k], x) + np.einsum("ij,nj->ni", self.w_hh[k], h[k]) + self.bias[k]
            i, f, g, o = np.split(gates, 4, axis=1)
            sigmoid = lambda z: np.float32(1.0) / (np.float32(1.0) + np.exp(-z))  # noqa: E731
            c_out[k] = sigmoid(f) * c[k] + sigmoid(i) * np.tanh(g)
            h_out[k] = sigmoid(o) * np.tanh(c_out[k])
            x = h_out[k]
        return x, h_out, c_out


class NumpyActor:
    """SB3's deterministic ``predict`` of a model's actor, in numpy (module docstring); same signature.

    ``state`` is the LSTM's ``(h, c)``, each ``(layers, N, hidden)``, for a recurrent policy (rows
    with ``episode_start`` restart from zeros), ``None`` otherwise.
    """

    def __init__(self, features: list[Layer], latent: list[Layer], head: list[Layer], squash: bool, low: np.ndarray,
                 high: np.ndarray, lstm: _LSTM | None = None) -> None:  # fmt: skip
        self.features, self.latent, self.head = features, latent, head
        self.squash, self.low, self.high, self.lstm = squash, low, high, lstm

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        x = _chain(self.features, obs[None] if single else obs)
        n = len(x)
        if self.lstm is not None:
            shape = (self.lstm.layers, n, self.lstm.hidden)
            h, c = (np.zeros(shape, np.float32), np.zeros(shape, np.float32)) if state is None else state
            if episode_start is not None:
                keep = (1.0 - np.asarray(episode_start, dtype=np.float32).reshape(1, n, 1)).astype(np.float32)
                h, c = h * keep, c * keep
            x, h, c = self.lstm.step(x, h, c)
            state = (h, c)
        actions = _chain(self.head, _chain(self.latent, x))
        if self.squash:
            actions = self.low + (np.float32(0.5) * (np.tanh(actions) + np.float32(1.0)) * (self.high - self.low))
        else:
            actions = np.clip(actions, self.low, self.high)
        return (actions[0] if single else actions), state


def _ppo(policy: Any, low: np.ndarray, high: np.ndarray) -> NumpyActor | None:
    extractor = policy.features_extractor if policy.share_features_extractor else policy.pi_features_extractor
    parts = [_layers(extractor), _layers(policy.mlp_extractor.policy_net), _layers(policy.action_net)]
    if any(p is None for p in parts) or policy.squash_output:
        return None
    lstm = None
    if hasattr(policy, "lstm_actor"):
        lstm = _LSTM(policy.lstm_actor)
    return NumpyActor(*parts, squash=False, low=low, high=high, lstm=lstm)


def _actor_critic_off_policy(actor: Any, low: np.ndarray, high: np.ndarray, tanh_last: bool) -> NumpyActor | None:
    latent = getattr(actor, "latent_pi", None)
    parts = [_layers(actor.features_extractor), _layers(latent) if latent is not None else [], _layers(actor.mu)]
    if any(p is None for p in parts):
        return None
    if tanh_last:  # TD3's mu ends in Tanh, and its predict unscales: the squash is the unscaling alone
        head = parts[2]
        return NumpyActor(parts[0], parts[1], head[:-1], squash=True, low=low, high=high)
    return NumpyActor(*parts, squash=True, low=low, high=high)


def numpy_actor(model: Any) -> NumpyActor | None:
    """The numpy actor of an SB3 (or sb3-contrib RecurrentPPO) model, or ``None`` where a layer is not supported."""
    from torch import nn

    space = model.action_space
    low, high = space.low.astype(np.float32), space.high.astype(np.float32)
    name = type(model).__name__
    if name in ("PPO", "RecurrentPPO"):
        return _ppo(model.policy, low, high)
    if name == "SAC":
        return _actor_critic_off_policy(model.policy.actor, low, high, tanh_last=False)
    if name == "TD3":
        mu = model.policy.actor.mu
        if not (isinstance(mu, nn.Sequential) and isinstance(mu[-1], nn.Tanh)):
            return None
        return _actor_critic_off_policy(model.policy.actor, low, high, tanh_last=True)
    return None
