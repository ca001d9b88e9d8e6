"""lqg_ftc and its robust member: the certificate, the gain regression on the linear plant, flights, batching, input."""

from itertools import product

import gymnasium as gym
import numpy as np
import pytest

import hv_envs  # noqa: F401
from baselines import lqg_robust
from baselines.linear import spectral_radius
from baselines.lqg import design_lqg_servo, sampled_lqg_loop
from baselines.lqg_ftc import MEMBER_GAINS, GainRegression, IdentifyingLQGPolicy, build_lqg_ftc
from baselines.lqg_robust import ROBUST_DECAY_RATE, ROBUST_GRID, cached_robust_lqg_design
from hv_envs.faults import FaultSpec, Scenario
from hv_envs.faults.scenarios import SEED000_COMMAND
from hv_envs.metrics import episode_metrics
from train.eval.runner import Episode, fly, run_episode

OUTPUTS_SERVO = {"observation": "outputs", "reference_rate": True}
VEHICLES = ["HypersonicSensorFault-v0", "FlexibleHypersonicSensorFault-v0"]


@pytest.fixture(scope="module", params=VEHICLES)
def env(request):
    return gym.make(request.param, **OUTPUTS_SERVO)


def test_the_robust_member_ships_for_both_vehicles(monkeypatch, tmp_path):
    """A fresh machine searches nothing: ``python -m train.leaderboard.designs`` ships it (re-run it on a change)."""

    def refuse(*args, **kwargs):
        raise AssertionError("the robust LQG needed a search: run python -m train.leaderboard.designs and commit")

    monkeypatch.setattr(lqg_robust, "robust_lqg_design", refuse)
    monkeypatch.setenv("HV_FTC_CACHE_DIR", str(tmp_path))
    for env_id in VEHICLES:
        design = cached_robust_lqg_design(gym.make(env_id, **OUTPUTS_SERVO))
        assert np.all(np.isfinite(design.gain)) and np.all(np.isfinite(design.kx))


def test_the_robust_member_is_stable_on_a_dense_grid_of_the_sensor_gain_box(env):
    """Certified by eigenvalues, not by the search's cost: the grid decays at the rate, a 15 x 15 grid is stable."""
    design = cached_robust_lqg_design(env)

    def rate(f_h, f_v):
        return np.log(spectral_radius(sampled_lqg_loop(design, np.array([f_h, f_v])))) / design.dt

    assert max(rate(*pair) for pair in product(ROBUST_GRID, repeat=2)) <= -0.99 * ROBUST_DECAY_RATE
    dense = np.linspace(ROBUST_GRID[0], ROBUST_GRID[-1], 15)
    assert max(rate(*pair) for pair in product(dense, repeat=2)) < 0.0
    # the plain designs it replaces are not: F_d = I departs at f = 0.5, F_d = 0.5 I at f = 1
    for f_design, f in (((1.0, 1.0), 0.5), ((0.5, 0.5), 1.0)):
        plain = design_lqg_servo(env, f_design=f_design)
        assert spectral_radius(sampled_lqg_loop(plain, np.array([f, f]))) > 1.0


def _gain_scenario(gain: float) -> Scenario:
    faults = tuple(FaultSpec("sensor", c, "gain", magnitude=gain) for c in ("h", "V"))
    return Scenario("test_sensor_gain", "h and V gains, no disturbance", "design", faults=faults,
                    command=SEED000_COMMAND, duration_s=60.0)  # fmt: skip


@pytest.mark.parametrize("gain", [0.6, 1.0])
def test_the_regression_reads_the_sensor_gain_exactly_on_the_linear_plant(env, gain):
    """On the linearization the relation det(zI - Phi) y = f C adj(zI - Phi) Gamma u holds: f to 1e-3."""
    linear = gym.make(env.spec.id, scenario=_gain_scenario(gain), plant="linear", **OUTPUTS_SERVO)
    policy = build_lqg_ftc(linear)
    log, _ = run_episode(linear, policy, 0)
    assert not episode_metrics(log)["departed"]
    f_hat = policy.state["f_hat"][0]
    assert f_hat == pytest.approx(gain, abs=1e-3)
    nearest = np.argmin(np.abs(np.log(np.array(MEMBER_GAINS) / gain)))
    assert policy.state["flown"][0] == 1 + nearest


@pytest.mark.parametrize("scenario, flown", [("nominal", (1.0,)), ("seed000_sensor_gain", (0.45, 0.55))])
def test_it_flies_nominal_and_seed000s_fault_without_being_told(env, scenario, flown):
    """Seed 000's fault with omega(t) for its 500 s, and the healthy vehicle, by the same policy."""
    policy = build_lqg_ftc(env)
    (result,) = fly(policy, env.spec.id, OUTPUTS_SERVO, [Episode(scenario, 0)])
    assert result["termination"] is None and result["score"] < 0.05  # measured (rigid): 0.007 nominal, 0.041 seed 000
    assert MEMBER_GAINS[policy.state["flown"][0] - 1] in flown


def test_rows_fly_independently_of_their_batch():
    env_id = VEHICLES[0]
    env = gym.make(env_id, **OUTPUTS_SERVO)
    episodes = [Episode("nominal", 0), Episode("validation_sensor_gain", 1000)]
    together = fly(build_lqg_ftc(env), env_id, OUTPUTS_SERVO, episodes)
    for episode, batched in zip(episodes, together, strict=True):
        (alone,) = fly(build_lqg_ftc(env), env_id, OUTPUTS_SERVO, [episode])
        assert alone["score"] == batched["score"] and alone["steps"] == batched["steps"]


def test_bad_members_and_arguments_are_refused_naming_them(env):
    robust = cached_robust_lqg_design(env)
    with pytest.raises(ValueError, match="common gains"):
        IdentifyingLQGPolicy(env, robust, [design_lqg_servo(env, f_design=(0.5, 1.0))])
    with pytest.raises(ValueError, match="common gains"):
        IdentifyingLQGPolicy(env, robust, [])
    with pytest.raises(ValueError, match="bandwidth"):
        GainRegression(robust, output=1, bandwidth=0.0)
    with pytest.raises(ValueError, match="output"):
        GainRegression(robust, output=2)
    with pytest.raises(ValueError, match="decay_rate"):
        lqg_robust.robust_lqg_design(env, decay_rate=-1.0)
    with pytest.raises(ValueError, match="grid"):
        lqg_robust.robust_lqg_design(env, grid=(0.0, 1.0))
    with pytest.raises(ValueError, match="sections"):
        GainRegression(robust, output=1, sections=0)
