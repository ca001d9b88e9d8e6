"""Bounded designs: the sampled loop, the input bound and decay LMIs, the robust full-state design, the cache.

The constraints are exercised on the one-rule model (a few seconds); the 9-rule bounded
designs use the same code and are verified in the seed 001 report.
"""

import gymnasium as gym
import numpy as np
import pytest
from scipy.signal import cont2discrete

import hv_envs  # noqa: F401
from baselines.fuzzy import policy as fuzzy_policy
from baselines.fuzzy import reliable
from baselines.fuzzy.policy import FuzzyPDCPolicy, cached_design, design_key
from baselines.fuzzy.takagi_sugeno import TSModel
from baselines.robust import verify_robust_design


@pytest.fixture(scope="module")
def env():
    return gym.make("HypersonicActuatorFault-v0", observation="full")


@pytest.fixture(scope="module")
def linear(env):
    return TSModel.linear(env)


@pytest.fixture(scope="module")
def robust(linear):
    return reliable.bounded_synthesis(linear, "actuator", bounds=(0.5, 1.0))


def test_sampled_model_is_the_zero_order_hold_plant_and_the_rectangle_rule_integrator(linear):
    a, b, _, _ = reliable.augmented(linear)
    a, b = a[0], b[0]
    phi, gamma = reliable.sampled_model(a, b, 0.05, 2)
    n = a.shape[0] - 2
    phi_p, gamma_p, *_ = cont2discrete((a[:n, :n], b[:n], np.eye(n), np.zeros((n, 2))), 0.05, "zoh")
    np.testing.assert_allclose(phi[:n, :n], phi_p, atol=1e-12)
    np.testing.assert_allclose(gamma[:n], gamma_p, atol=1e-12)
    np.testing.assert_allclose(phi[n:, :n], 0.05 * a[n:, :n])
    np.testing.assert_array_equal(phi[n:, n:], np.eye(2))
    np.testing.assert_array_equal(gamma[n:], 0.0)


def test_robust_design_is_certified_without_the_lmi(robust):
    check = verify_robust_design(robust)
    assert check["max_real"] < -reliable.BOUNDED_DECAY_RATE
    assert check["sampled_spectral_radius"] < 1.0
    assert check["hinf_norm_max"] <= check["rho"]
    assert check["max_row_gain_norm"] <= robust.result.certificate["input_bound"] * (1 + 1e-6)
    assert robust.result.verification["lemma3_max_eig"] < 0


def test_input_bound_rule_doubles_the_smallest_feasible_bound(linear, robust):
    tightest = reliable.synthesize(
        linear, "actuator", bounds=(0.5, 1.0), decay_rate=0.1, input_bound=0, sampling_period=0.05
    ).result.certificate["input_bound"]
    assert robust.result.certificate["input_bound"] == pytest.approx(2 * tightest)
    with pytest.raises(reliable.SynthesisInfeasible):
        reliable.synthesize(
            linear, "actuator", bounds=(0.5, 1.0), decay_rate=0.1, input_bound=0.5 * tightest, sampling_period=0.05
        )


def test_unbounded_sampled_design_is_what_the_sampled_region_prevents(linear):
    paper = reliable.synthesize(linear, "actuator", bounds=(0.5, 1.0))
    bounded = reliable.synthesize(linear, "actuator", bounds=(0.5, 1.0), sampling_period=0.05)
    a, b, _, _ = reliable.augmented(linear)
    radius = [
        np.max(np.abs(np.linalg.eigvals(reliable.sampled_loop(a[0], b[0], d.K[0], 0.05)))) for d in (paper, bounded)
    ]
    assert radius[0] > 1.0 > radius[1]  # the paper's gains are unstable when sampled at 20 Hz


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"decay_rate": -0.1}, "decay_rate=-0.1"),
        ({"decay_rate": float("nan")}, "decay_rate=nan"),
        ({"input_bound": -1.0}, "input_bound=-1.0"),
        ({"pole_disk": 0.05, "decay_rate": 0.1}, "pole_disk=0.05"),
        ({"sampling_period": 0.0}, "sampling_period=0.0"),
        ({"rho": 0, "input_bound": 0}, "both ask for a minimum"),
    ],
)
def test_bad_bound_options_raise(linear, kwargs, match):
    with pytest.raises(ValueError, match=match):
        reliable.synthesize(linear, "actuator", **kwargs)


def test_cache_stores_arrays_and_reloads_the_same_design(env, tmp_path, monkeypatch):
    monkeypatch.setenv("HV_FTC_CACHE_DIR", str(tmp_path))
    first = cached_design(env, "nominal", linear=True)
    files = list(tmp_path.glob("fuzzy_*.npz"))
    assert len(files) == 1
    with np.load(files[0], allow_pickle=False) as data:  # no object arrays: loads without pickle
        assert "meta" in data and "gain_K" in data
    calls = []
    monkeypatch.setattr(fuzzy_policy, "synthesize", lambda *a, **k: calls.append(1))
    second = cached_design(env, "nominal", linear=True)
    assert not calls
    np.testing.assert_array_equal(second.K, first.K)
    assert second.result.certificate == first.result.certificate and second.bounds == first.bounds


def test_torn_cache_file_is_recomputed(env, tmp_path, monkeypatch):
    monkeypatch.setenv("HV_FTC_CACHE_DIR", str(tmp_path))
    first = cached_design(env, "nominal", linear=True)
    (path,) = tmp_path.glob("fuzzy_*.npz")
    path.write_bytes(b"not a zip")
    again = cached_design(env, "nominal", linear=True)
    np.testing.assert_allclose(again.K, first.K, rtol=1e-6)


def test_cache_key_changes_with_the_code_the_arguments_and_the_model(env, linear, monkeypatch, tmp_path):
    key = design_key(linear, "nominal", {})
    assert design_key(linear, "nominal", {"decay_rate": 0.1}) != key
    assert design_key(linear, "actuator", {}) != key
    assert design_key(TSModel.from_env(env), "nominal", {}) != key
    source = tmp_path / "changed.py"
    source.write_text("# a changed synthesis module\n")

    class Module:
        __file__ = str(source)

    monkeypatch.setattr(fuzzy_policy, "_SYNTHESIS_MODULES", (*fuzzy_policy._SYNTHESIS_MODULES, Module))
    assert design_key(linear, "nominal", {}) != key
    monkeypatch.setattr(fuzzy_policy.hv_envs, "__version__", "0.0.0-test")
    assert design_key(linear, "nominal", {}) != key


def test_one_rule_policy_flies_the_design_scenario(robust):
    env = gym.make("HypersonicActuatorFault-v0", observation="full", scenario="seed001_actuator_gain")
    policy = FuzzyPDCPolicy(env, robust, "robust_state_feedback")
    obs, _ = env.reset(seed=0)
    actions, start = [], True
    for _ in range(200):
        action, _ = policy.predict(obs, episode_start=np.array([start]))
        start = False
        actions.append(action)
        obs, _, terminated, _, _ = env.step(action)
        assert not terminated
    assert np.mean(np.any(np.abs(actions) >= 0.999, axis=1)) < 0.05
