"""hv-ftc-bench environments: hypersonic vehicles, faults and tracking tasks for Gymnasium.

Importing this package registers the env ids (Gymnasium 1.x has no plugin loader)::

    import gymnasium as gym
    import hv_envs

    env = gym.make("HypersonicSensorFault-v0")

``gym.make("hv_envs:HypersonicSensorFault-v0")`` imports the package itself.
This package imports neither cvxpy nor torch.
"""

from dataclasses import dataclass

from gymnasium.envs.registration import register, registry

__version__ = "0.1.0"


@dataclass(frozen=True)
class EnvId:
    """What a registered id fixes: its vehicle, the target of its design faults, its default scenario.

    Attributes
    ----------
    vehicle : str
        A key of :data:`hv_envs.models.VEHICLES`.
    target : {"sensor", "actuator"}
        Where the id's faults act: its default (design) scenario's, and the training distribution's.
    scenario : str
        The default scenario: the design faults of the papers.
    observation : str
        The default observation (``"full"`` where the paper's design measures every state).
    """

    vehicle: str
    target: str
    scenario: str
    observation: str = "outputs"

    @property
    def kwargs(self) -> dict[str, str]:
        """The ``gym.make`` kwargs the id registers."""
        out = {"vehicle": self.vehicle, "scenario": self.scenario}
        if self.observation != "outputs":
            out["observation"] = self.observation
        return out


#: The registered ids: the one table every other module reads.
ENV_IDS: dict[str, EnvId] = {
    # ---------------------------------------------------------------- CRM rigid
    "HypersonicSensorFault-v0": EnvId("crm_rigid", "sensor", "seed000_sensor_gain"),
    "HypersonicActuatorFault-v0": EnvId("crm_rigid", "actuator", "seed001_actuator_gain"),
    # ---------------------------------------------------------------- CRM flexible (calibrated)
    # Seed 001's state feedback measures every state: observation="full" by default.
    "FlexibleHypersonicSensorFault-v0": EnvId("crm_flexible", "sensor", "seed001_sensor_gain", "full"),
    "FlexibleHypersonicActuatorFault-v0": EnvId("crm_flexible", "actuator", "seed001_actuator_gain", "full"),
}


def env_id_for(vehicle: str, target: str) -> str:
    """The registered id of ``vehicle`` whose faults act on ``target`` (``"sensor"`` or ``"actuator"``).

    Raises
    ------
    ValueError
        If no id has that vehicle and target.
    """
    for env_id, spec in ENV_IDS.items():
        if spec.vehicle == vehicle and spec.target == target:
            return env_id
    pairs = sorted((s.vehicle, s.target) for s in ENV_IDS.values())
    raise ValueError(f"no env id for vehicle={vehicle!r}, target={target!r}; allowed pairs: {pairs}")


for _env_id, _spec in ENV_IDS.items():
    if _env_id not in registry:
        register(
            id=_env_id,
            entry_point="hv_envs.envs:HypersonicEnv",
            vector_entry_point="hv_envs.envs.vector:HypersonicVectorEnv",
            kwargs=_spec.kwargs,
        )

__all__ = ["ENV_IDS", "EnvId", "__version__", "env_id_for"]
