"""Seed 001's T-S fuzzy model and reliable controllers (on the rigid vehicle, for speed)."""

import gymnasium as gym
import numpy as np
import pytest

import hv_envs  # noqa: F401
from baselines.exceptions import SynthesisInfeasible
from baselines.fuzzy import reliable
from baselines.fuzzy.policy import FuzzyPDCPolicy, cached_design
from baselines.fuzzy.takagi_sugeno import ALPHA_BOUNDS_DEG, RULES, V_BOUNDS_FTPS, TSModel, memberships, triangular


@pytest.fixture(scope="module")
def env():
    return gym.make("HypersonicActuatorFault-v0", observation="full")


@pytest.fixture(scope="module")
def ts(env):
    return TSModel.from_env(env)


@pytest.fixture(scope="module")
def actuator_design(ts):
    return reliable.synthesize(ts, "actuator")


def test_memberships_sum_to_one_and_reproduce_the_rule_table(ts):
    rng = np.random.default_rng(0)
    v = rng.uniform(6000, 9500, 500)
    a = np.radians(rng.uniform(-3, 6, 500))
    h = memberships(v, a, ts.x_trim[1], ts.x_trim[2])
    assert np.all(h >= 0)
    np.testing.assert_allclose(h.sum(axis=1), 1.0, atol=1e-12)
    v_levels = (V_BOUNDS_FTPS[0], ts.x_trim[1], V_BOUNDS_FTPS[1])
    a_levels = (np.radians(ALPHA_BOUNDS_DEG[0]), ts.x_trim[2], np.radians(ALPHA_BOUNDS_DEG[1]))
    for i, (iv, ia) in enumerate(RULES):
        weights = memberships(v_levels[iv], a_levels[ia], ts.x_trim[1], ts.x_trim[2])
        assert weights[i] == 1.0  # at its rule point, rule i alone fires
    left = (7702.08 - 7000.0) / (7702.08 - 6400.0)
    np.testing.assert_allclose(triangular(7000.0, 6400, 7702.08, 9000), [left, 1 - left, 0.0], atol=1e-12)


def test_ts_model_matches_the_vector_field_at_each_rule_point(ts):
    for point in ts.points:
        exact, blended = ts.vector_field_error(point)
        np.testing.assert_allclose(blended, exact, atol=1e-10)


def test_ts_model_approximates_the_vector_field_inside_the_box(ts):
    rng = np.random.default_rng(1)
    errors = []
    for _ in range(50):
        x = ts.x_trim.copy()
        x[1] = rng.uniform(*V_BOUNDS_FTPS)
        x[2] = x[3] = np.radians(rng.uniform(*ALPHA_BOUNDS_DEG))
        exact, blended = ts.vector_field_error(x)
        errors.append(np.linalg.norm(blended - exact) / max(np.linalg.norm(exact), 1e-9))
    # measured on the rigid CRM (200 points): median relative error 0.063, 90th percentile 0.097
    assert np.median(errors) < 0.1


def test_theorem1_gains_stabilize_local_and_blended_loops_but_not_when_sampled(actuator_design):
    r = actuator_design.result
    assert r.verification["lemma3_max_eig"] < 0 and r.verification["X_min_eig"] > 0
    check = reliable.closed_loop_check(actuator_design, n_grid=5)
    assert check["local_max_real"] < 0 and check["blended_max_real"] < 0, check
    # the published LMIs bound no gain: poles of hundreds of rad/s, unstable at the 0.05 s control period
    assert check["fastest_local_pole"] > 100 and check["sampled_spectral_radius"] > 1 and not check["stable"]
    assert r.compile_time_s > 0 and r.solve_time_s > 0


def test_theorem2_has_no_certified_solution(ts):
    with pytest.raises(SynthesisInfeasible):
        reliable.synthesize(ts, "sensor", eps_grid=(0.1,))


def test_bad_case_raises(ts):
    with pytest.raises(ValueError, match="case='both'"):
        reliable.synthesize(ts, "both")


def test_policy_is_deterministic_and_resets(env, actuator_design):
    policy = FuzzyPDCPolicy(env, actuator_design)

    def rollout():
        obs, info = env.reset(seed=0)
        out, start = [], True
        for _ in range(100):
            a, _ = policy.predict(obs, episode_start=np.array([start]))
            start = False
            out.append(a)
            obs, _, terminated, _, info = env.step(a)
            assert not terminated
        return np.array(out)

    np.testing.assert_array_equal(rollout(), rollout())
    with pytest.raises(ValueError, match="observation='full'"):
        FuzzyPDCPolicy(gym.make("HypersonicActuatorFault-v0"), actuator_design)


def test_every_builtin_flies_from_shipped_designs_that_match_the_code_and_model(monkeypatch):
    """A fresh machine synthesizes nothing: the leaderboard's designs ship, keyed by the code that made them."""
    import baselines.fuzzy.policy as fuzzy_policy
    from train.leaderboard.registry import BUILTIN, build_policy

    def refuse(*args, **kwargs):
        raise AssertionError("a built-in needed a synthesis: run python -m train.leaderboard.designs and commit")

    monkeypatch.setattr(fuzzy_policy, "synthesize", refuse)
    monkeypatch.setattr(fuzzy_policy, "bounded_synthesis", refuse)
    monkeypatch.setattr(fuzzy_policy, "_cache_dir", lambda: fuzzy_policy.SHIPPED_DIR / "no-cache")
    monkeypatch.setattr(fuzzy_policy, "_USED", {})
    for spec in BUILTIN.values():
        for vehicle in spec.vehicles:
            build_policy(spec.name, gym.make(hv_envs.env_id_for(vehicle, "actuator"), **spec.env_kwargs))
    shipped = {p.name for p in fuzzy_policy.SHIPPED_DIR.glob("*.npz")}
    assert shipped == set(fuzzy_policy._USED), "the package ships exactly the designs the built-ins use"


def test_the_feedforward_option_makes_the_pdc_law_a_two_degree_of_freedom_servo():
    from baselines.linear import reference_env_kwargs
    from hv_envs.metrics import episode_metrics
    from train.eval.runner import run_episode

    env = gym.make("HypersonicActuatorFault-v0", scenario="nominal", observation="full", **reference_env_kwargs(2))
    design = cached_design(env, "nominal", bounded=True)
    scores = [
        episode_metrics(run_episode(env, FuzzyPDCPolicy(env, design, feedforward=order, acceleration_lag_s=1.0), 0)[0])
        for order in (None, 2)
    ]
    assert scores[1]["score"] < 0.1 * scores[0]["score"] and not scores[1]["departed"]
    with pytest.raises(ValueError, match="feedforward=3"):
        FuzzyPDCPolicy(env, design, feedforward=3)
