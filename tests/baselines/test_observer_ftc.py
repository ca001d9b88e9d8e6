"""Seed 000's observer-based FTC: Theorem 2 on our vehicle, the certified route, the policy."""

import gymnasium as gym
import numpy as np
import pytest

import hv_envs  # noqa: F401
from baselines.exceptions import SynthesisInfeasible
from baselines.linear import ScaledPlant, lqr_gain
from baselines.lqr import LQRIntegralPolicy
from baselines.observer_ftc import (
    ObserverFTCPolicy,
    design_observer_ftc,
    fixed_k_synthesis,
    reference_model,
    stability_range,
    theorem2,
)


@pytest.fixture(scope="module")
def env():
    return gym.make("HypersonicSensorFault-v0")


@pytest.fixture(scope="module")
def ftc(env):
    return design_observer_ftc(env)


@pytest.fixture(scope="module")
def nominal(env):
    return design_observer_ftc(env, f_design=(1.0, 1.0))


def test_reference_model_is_hurwitz_with_unit_dc_gain(env):
    plant = ScaledPlant.from_env(env)
    am, bm = reference_model(plant)
    assert np.max(np.linalg.eigvals(am).real) < 0
    np.testing.assert_allclose(-plant.C @ np.linalg.solve(am, bm), np.eye(2), atol=1e-10)


def test_theorem2_is_sound_on_a_stable_plant():
    i2 = np.eye(2)
    plant = ScaledPlant(-np.eye(2), i2.copy(), i2.copy(), i2, i2, i2)
    am, bm = reference_model(plant)
    result = theorem2(plant, am, bm, 0.5 * i2)
    v = result.verification
    assert v["closed_loop_hurwitz"] and v["hinf_norm"] <= result.certificate["eta"]
    assert v["lmi30_max_eig"] < 0 and v["lmi35_max_eig"] < 0


def test_theorem2_is_infeasible_on_the_vehicle(env):
    plant = ScaledPlant.from_env(env)
    am, bm = reference_model(plant)
    for eta in (None, 0.8):
        with pytest.raises(SynthesisInfeasible):
            theorem2(plant, am, bm, np.diag([0.5, 0.5]), eta=eta)


def test_seed000_observer_with_lqr_gain_is_infeasible_at_half_sensor_gain(env):
    plant = ScaledPlant.from_env(env)
    n, m = plant.B.shape
    km = lqr_gain(plant.A, plant.B, np.eye(n), np.eye(m))
    am = plant.A - plant.B @ km
    bm = plant.B @ -np.linalg.inv(plant.C @ np.linalg.solve(am, plant.B))
    with pytest.raises(SynthesisInfeasible):
        fixed_k_synthesis(plant, am, bm, np.diag([0.5, 0.5]), -km, fault_aware=False)


def test_certified_design_at_the_design_fault(ftc):
    assert ftc.theorem2_failure is not None and "infeasible" in ftc.theorem2_failure
    r, v = ftc.result, ftc.result.verification
    print(r.summary())
    assert v["closed_loop_hurwitz"]
    assert v["hinf_norm"] <= r.certificate["eta"] * (1 + 1e-6)
    assert v["theorem1_lmi_max_eig_rel"] < 1e-9
    assert v["observer_poles_max_abs"] <= 10.0 * (1 + 1e-6)
    assert r.compile_time_s > 0 and r.solve_time_s > 0
    np.testing.assert_array_equal(r.scaling["Tu"], ftc.plant.Tu)


def test_robustness_over_sensor_gains(ftc, nominal):
    factors = np.round(np.arange(0.3, 1.31, 0.02), 2)
    _, ok_ftc = stability_range(ftc.plant, ftc.result, factors)
    _, ok_nom = stability_range(nominal.plant, nominal.result, factors)
    idx = {f: i for i, f in enumerate(factors)}
    assert ok_ftc[idx[0.5], idx[0.5]] and not ok_ftc[idx[1.0], idx[1.0]]
    assert ok_nom[idx[1.0], idx[1.0]] and not ok_nom[idx[0.5], idx[0.5]]
    diag_ftc = [f for f in factors if ok_ftc[idx[f], idx[f]]]
    diag_nom = [f for f in factors if ok_nom[idx[f], idx[f]]]
    # both designs are fragile: stable only in a narrow band around their design point
    # (measured: FTC f in [0.50, 0.54], nominal f in [0.98, 1.08] on the diagonal f_h = f_V)
    assert min(diag_ftc) >= 0.46 and max(diag_ftc) <= 0.6
    assert min(diag_nom) >= 0.9 and max(diag_nom) <= 1.15


def fly(env_id, policy, **kwargs):
    env = gym.make(env_id, **kwargs)
    obs, info = env.reset(seed=0)
    start, actions = True, []
    while True:
        action, _ = policy.predict(obs, episode_start=np.array([start]))
        start = False
        actions.append(action)
        obs, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            return terminated, info, np.array(actions)


def test_ftc_flies_the_calm_seed000_scenario(env, ftc):
    terminated, info, _ = fly(
        "HypersonicSensorFault-v0", ObserverFTCPolicy(env, ftc), scenario="seed000_sensor_gain_calm"
    )
    assert not terminated and info["time_s"] == pytest.approx(500.0)


def test_observer_designs_depart_under_the_seed000_disturbance(env, ftc):
    terminated, info, _ = fly("HypersonicSensorFault-v0", ObserverFTCPolicy(env, ftc), episode_s=30.0)
    assert terminated and info["termination"] == "alpha_out_of_envelope"


def test_lqr_integral_flies_the_seed000_scenario():
    env = gym.make("HypersonicSensorFault-v0", observation="full")
    terminated, info, _ = fly("HypersonicSensorFault-v0", LQRIntegralPolicy(env), observation="full")
    assert not terminated


def test_policy_is_deterministic_and_resets(env, ftc):
    policy = ObserverFTCPolicy(env, ftc)
    _, _, a1 = fly("HypersonicSensorFault-v0", policy, scenario="seed000_sensor_gain_calm", episode_s=20.0)
    _, _, a2 = fly("HypersonicSensorFault-v0", policy, scenario="seed000_sensor_gain_calm", episode_s=20.0)
    np.testing.assert_array_equal(a1, a2)
    fresh = ObserverFTCPolicy(env, ftc)
    _, _, a3 = fly("HypersonicSensorFault-v0", fresh, scenario="seed000_sensor_gain_calm", episode_s=20.0)
    np.testing.assert_array_equal(a1, a3)
    batch = np.zeros((3, env.observation_space.shape[0]), dtype=np.float32)
    actions, state = policy.predict(batch, episode_start=np.ones(3, dtype=bool))
    assert actions.shape == (3, 2) and state is None


def test_lqr_requires_full_observation(env):
    with pytest.raises(ValueError, match="observation='full'"):
        LQRIntegralPolicy(env)


def test_disturbance_weight_is_the_envs_seed000_amplitude(env):
    from baselines.observer_ftc import disturbance_weight
    from hv_envs.tasks import Disturbance, disturbance_derivative

    v_trim = env.unwrapped.trim_point.x[1]
    d = Disturbance("seed000")
    sin_peak = disturbance_derivative(d, np.pi / 2, v_trim, 5)  # sin t = 1, cos t = 0
    cos_peak = disturbance_derivative(d, 0.0, v_trim, 5)  # cos t = 1
    physical = np.maximum(np.abs(sin_peak), np.abs(cos_peak))
    plant = ScaledPlant.from_env(env)
    np.testing.assert_allclose(np.diag(disturbance_weight(plant)), physical / np.diag(plant.Tx), rtol=1e-12)


@pytest.fixture(scope="module")
def weighted(env):
    from baselines.observer_ftc import WEIGHTED_LQR_Q_OUTPUT

    return design_observer_ftc(env, weighted=True, lqr_q_output=WEIGHTED_LQR_Q_OUTPUT)


def test_weighted_design_certifies_below_10_checked_by_its_own_norm(env, weighted):
    from baselines.lmi import sigma_max
    from baselines.observer_ftc import closed_loop, disturbance_weight

    r = weighted.result
    assert r.certificate["eta"] < 10
    assert r.verification["hinf_norm"] <= r.certificate["eta"] * (1 + 1e-6)
    g, p = r.gains, weighted.plant
    at, bt = closed_loop(p, g["Am"], g["Bm"], g["F"], g["K"], g["L"], f_design=g["F_obs"])
    bt = bt @ np.block([[disturbance_weight(p), np.zeros((5, 2))], [np.zeros((2, 5)), np.eye(2)]])
    ct = np.hstack([np.zeros((2, 5)), p.C, np.zeros((2, 5))])
    sweep = max(sigma_max(at, bt, ct, np.zeros((2, 7)), w) for w in np.logspace(-4, 3, 400))
    assert sweep <= r.verification["hinf_norm"] * (1 + 1e-9)
    assert sweep == pytest.approx(r.verification["hinf_norm"], rel=1e-3)


def test_weighted_output_weight_is_the_smallest_decade_below_10(env):
    from baselines.observer_ftc import WEIGHTED_LQR_Q_OUTPUT

    below = design_observer_ftc(env, weighted=True, lqr_q_output=WEIGHTED_LQR_Q_OUTPUT / 10)
    assert below.result.certificate["eta"] >= 10


def test_policies_sampled_loops_are_stable_at_the_design_fault(env, ftc, weighted):
    for design in (ftc, weighted):
        phi = ObserverFTCPolicy(env, design).sampled_closed_loop(0.5 * np.eye(2))
        assert np.max(np.abs(np.linalg.eigvals(phi))) < 1
    # an input gain error is modelled: a zero input gain leaves the unstable airframe open loop
    assert np.max(np.abs(np.linalg.eigvals(ObserverFTCPolicy(env, ftc).sampled_closed_loop(0.5 * np.eye(2), 0.0)))) > 1
