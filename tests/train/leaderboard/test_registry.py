"""The policy table: content hashes, user policies anywhere, and every bad policy refused before it flies."""

import shutil
import textwrap

import gymnasium as gym
import numpy as np
import pytest

import hv_envs  # noqa: F401
from train import ZOO_DIR
from train.leaderboard.registry import BUILTIN, build_policy, check_policy, policy_content_hash, policy_spec

ENV = "HypersonicSensorFault-v0"


def test_one_table_holds_every_builtin_with_its_factory_and_code():
    for name, spec in BUILTIN.items():
        assert spec.name == name and callable(spec.factory) and spec.code and spec.kind == "classical"


def test_content_hash_follows_the_weights_file(tmp_path):
    model = tmp_path / "agent" / "model.zip"
    model.parent.mkdir()
    shutil.copy(ZOO_DIR / "ppo_rigid_actuator" / "model.zip", model)
    before = policy_content_hash(str(model))
    assert before == policy_content_hash(str(model))
    with model.open("ab") as handle:
        handle.write(b"\0")
    assert policy_content_hash(str(model)) != before
    assert policy_content_hash("lqr_integral") != policy_content_hash("fuzzy_nominal")


def test_a_builtins_hash_covers_the_designs_the_package_ships():
    """A design file edited by hand keeps the key inside it: its bytes must re-key the built-ins that fly it."""
    from baselines.design_store import SHIPPED_DIR

    shipped = SHIPPED_DIR / "crm_rigid_robust_lqg.npz"
    original = shipped.read_bytes()
    before = policy_content_hash("lqg_ftc")
    try:
        shipped.write_bytes(original + b"\0")
        assert policy_content_hash("lqg_ftc") != before
    finally:
        shipped.write_bytes(original)
    assert policy_content_hash("lqg_ftc") == before


_USER_POLICY = '''
import numpy as np
from helper import GAIN


class Hold:
    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(observation)
        return np.zeros((*obs.shape[:-1], 2), dtype=np.float32) + GAIN, None


def make(env):
    """Hold trim (a user's policy outside the repository)."""
    return Hold()


not_callable = 3


def no_predict(env):
    return object()


def returns_none(env):
    class P:
        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            return None, None
    return P()


def wrong_shape(env):
    class P:
        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            return np.zeros(5, dtype=np.float32), None
    return P()
'''


@pytest.fixture()
def user_dir(tmp_path):
    (tmp_path / "mypolicy.py").write_text(textwrap.dedent(_USER_POLICY))
    (tmp_path / "helper.py").write_text("GAIN = 0.0\n")
    return tmp_path


def test_a_policy_in_a_file_anywhere_flies_without_pythonpath_and_is_keyed_by_its_sources(user_dir, monkeypatch):
    monkeypatch.syspath_prepend(str(user_dir))  # its helper module is importable from its directory
    name = f"{user_dir / 'mypolicy.py'}:make"
    spec = policy_spec(name)
    assert spec.kind == "user" and spec.description == "Hold trim (a user's policy outside the repository)."
    env = gym.make(ENV)
    check_policy(name, env)
    assert build_policy(name, env).predict(np.zeros(8))[0].shape == (2,)
    before = policy_content_hash(name)
    (user_dir / "helper.py").write_text("GAIN = 0.0  # edited\n")
    assert policy_content_hash(name) != before  # an imported file of its own directory counts
    after_helper = policy_content_hash(name)
    (user_dir / "mypolicy.py").write_text((user_dir / "mypolicy.py").read_text() + "\n# edited\n")
    assert policy_content_hash(name) != after_helper  # and its own source, wherever it lives


@pytest.mark.parametrize(
    ("attr", "message"),
    [
        ("not_callable", "'not_callable' is a int, not a callable factory"),
        ("no_such_attr", "the module has no attribute 'no_such_attr'"),
        ("no_predict", "returned a object without a predict method"),
        ("returns_none", "expected a finite action of shape"),
        ("wrong_shape", "expected a finite action of shape"),
    ],
)
def test_a_bad_user_policy_is_refused_when_loaded_naming_it(user_dir, monkeypatch, attr, message):
    monkeypatch.syspath_prepend(str(user_dir))
    name = f"{user_dir / 'mypolicy.py'}:{attr}"
    with pytest.raises(ValueError, match=message) as info:
        policy_spec(name) and check_policy(name, gym.make(ENV))
    assert repr(name)[1:-1] in str(info.value)


def test_bad_names_say_what_is_allowed_and_the_closest_match():
    with pytest.raises(ValueError, match="Did you mean 'lqr_integral'"):
        policy_spec("lqr_integrall")
    with pytest.raises(ValueError, match="no such SB3 model file"):
        policy_spec("/nonexistent/agent.zip")
    with pytest.raises(ValueError, match="cannot import 'no_such_module'.*PYTHONPATH"):
        policy_spec("no_such_module:factory")
    with pytest.raises(ValueError, match="no such file"):
        policy_spec("/nonexistent/mypolicy.py:make")


def test_npz_policies_are_checked_against_their_law(tmp_path):
    source = ZOO_DIR / "ars_residual_rigid_actuator"
    run = tmp_path / "run"
    run.mkdir()
    shutil.copy(source / "config.json", run / "config.json")
    env = gym.make("HypersonicActuatorFault-v0", **policy_spec("zoo/ars_residual_rigid_actuator").env_kwargs)
    arrays = dict(np.load(source / "policy.npz"))
    for broken, message in (
        ({k: v for k, v in arrays.items() if k != "mean"}, "lacks the arrays \\['mean'\\]"),
        ({**arrays, "weights": arrays["weights"][:, :-1]}, "do not fit its law"),
    ):
        np.savez(run / "policy.npz", **broken)
        with pytest.raises(ValueError, match=message):
            build_policy(str(run / "policy.npz"), env)
    (run / "policy.npz").write_bytes(b"")
    with pytest.raises(ValueError, match="not a readable ARS policy.npz"):
        build_policy(str(run / "policy.npz"), env)
    empty = tmp_path / "empty.zip"
    empty.write_bytes(b"")
    with pytest.raises(ValueError, match="is not a stable-baselines3 model zip"):
        policy_spec(str(empty))
    (tmp_path / "a_directory.zip").mkdir()
    with pytest.raises(ValueError, match="no such SB3 model file"):
        policy_spec(str(tmp_path / "a_directory.zip"))


#: The 2-DOF servos and the outputs track's LQG servos (issue #29).
SERVOS = (
    "lqr_servo",
    "robust_servo",
    "fuzzy_reliable_actuator_servo",
    "fuzzy_nominal_servo",
    "robust_state_feedback_servo",
    "lqg_servo",
    "lqg_servo_seed000",
    "lqg_mmae",
)


@pytest.mark.parametrize("name", SERVOS)
def test_the_registry_builds_each_servo_on_each_of_its_vehicles_and_it_acts(name):
    spec = BUILTIN[name]
    assert spec.track == ("outputs" if name.startswith("lqg") else "full")
    for vehicle in spec.vehicles:
        env = gym.make(hv_envs.env_id_for(vehicle, "actuator"), **spec.env_kwargs)
        policy = build_policy(name, env)
        obs, _ = env.reset(seed=0)
        for step in range(5):
            action, _ = policy.predict(obs, episode_start=np.array([step == 0]))
            assert action.shape == (2,) and np.all(np.isfinite(action))
            obs, *_ = env.step(action)
