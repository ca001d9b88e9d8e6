"""Hardening: safe config parsing, CLIs, agent loading, the JSONL store, interruption, packaging."""

import json

import pytest
import yaml

import hv_envs  # noqa: F401
from train.sb3 import HYPERPARAMS_DIR, build_parser, parse_hyperparameter

# ------------------------------------------------------------------ config strings (train.sb3)


def test_every_shipped_hyperparameter_string_parses():
    for path in HYPERPARAMS_DIR.glob("*.yml"):
        for entry in (yaml.safe_load(path.read_text()) or {}).values():
            for value in entry.values():
                parse_hyperparameter(value)  # raises on anything outside the grammar


def test_the_grammar_covers_rl_zoo_forms():
    import torch.nn

    assert parse_hyperparameter("dict(activation_fn=nn.ReLU, net_arch=[64, 64])") == {
        "activation_fn": torch.nn.ReLU,
        "net_arch": [64, 64],
    }
    assert parse_hyperparameter("dict(activation_fn=th.nn.Tanh, ortho_init=False)")["activation_fn"] is torch.nn.Tanh
    assert parse_hyperparameter("{'norm_obs': True, 'norm_reward': False}") == {"norm_obs": True, "norm_reward": False}
    assert parse_hyperparameter("dict(log_std_init=-2.0)") == {"log_std_init": -2.0}
    assert parse_hyperparameter("lin_3e-4")(0.5) == pytest.approx(1.5e-4)
    assert parse_hyperparameter(0.99) == 0.99 and parse_hyperparameter("MlpPolicy") == "MlpPolicy"


@pytest.mark.parametrize(
    "text",
    [
        "[__import__('os').getpid()]",
        "dict(x=open('/etc/passwd').read())",
        "[().__class__.__bases__[0].__subclasses__()]",
        "dict(activation_fn=nn.Module)",
        "dict(activation_fn=os.system)",
        "[1 + 2]",
        "dict(**{'a': 1})",
        "dict([('a', 1)])",
        "[lambda: 0]",
        "[x for x in range(3)]",
        "dict(net_arch=[64,",
    ],
)
def test_code_in_a_config_string_is_refused(text):
    with pytest.raises(ValueError, match="hyper-parameter"):
        parse_hyperparameter(text)


def test_sb3_cli_help_prog_and_progress_bar_pair(capsys):
    parser = build_parser()
    assert parser.prog == "python -m train.sb3"
    for action in parser._actions:
        assert action.help, f"{action.option_strings} has no help"
    assert parser.parse_args(["--no-progress-bar"]).progress_bar is False
    assert parser.parse_args(["--progress-bar"]).progress_bar is True
    assert parser.parse_args([]).progress_bar is True
    with pytest.raises(SystemExit):
        parser.parse_args(["--env-kwargs", "[1]"])
    assert "must be a JSON object" in capsys.readouterr().err
