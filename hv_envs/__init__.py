"""hv-ftc-bench environments: hypersonic vehicles, faults and tracking tasks for Gymnasium.

Importing this package registers the env ids (Gymnasium 1.x has no plugin loader)::

    import gymnasium as gym
    import hv_envs

    env = gym.make("HypersonicSensorFault-v0")

``gym.make("hv_envs:HypersonicSensorFault-v0")`` imports the package itself.
This package imports neither cvxpy nor torch.
"""

from gymnasium.envs.registration import register, registry

__version__ = "0.1.0"

#: Registered ids with their fixed vehicle and default scenario.
ENV_IDS: dict[str, dict[str, str]] = {
    # ---------------------------------------------------------------- CRM rigid
    "HypersonicSensorFault-v0": {"vehicle": "crm_rigid", "scenario": "seed000_sensor_gain"},
    "HypersonicActuatorFault-v0": {"vehicle": "crm_rigid", "scenario": "seed001_actuator_gain"},
    # ---------------------------------------------------------------- CRM flexible (calibrated)
    # Seed 001's state feedback measures every state: observation="full" by default.
    "FlexibleHypersonicSensorFault-v0": {
        "vehicle": "crm_flexible",
        "scenario": "seed001_sensor_gain",
        "observation": "full",
    },
    "FlexibleHypersonicActuatorFault-v0": {
        "vehicle": "crm_flexible",
        "scenario": "seed001_actuator_gain",
        "observation": "full",
    },
}

for _env_id, _kwargs in ENV_IDS.items():
    if _env_id not in registry:
        register(
            id=_env_id,
            entry_point="hv_envs.envs:HypersonicEnv",
            vector_entry_point="hv_envs.envs.vector:HypersonicVectorEnv",
            kwargs=dict(_kwargs),
        )

__all__ = ["ENV_IDS", "__version__"]
