"""Every command line documents every flag and names itself as it is run."""

import pytest


@pytest.mark.parametrize(
    ("module", "command"),
    [("train.agents.sb3", "train.agents.sb3"), ("train.leaderboard.zoo", "train.leaderboard.zoo"),
     ("train.leaderboard.main", "train.leaderboard")],
)  # fmt: skip
def test_every_cli_flag_has_help_and_the_prog_is_python_m(module, command):
    import argparse
    import importlib

    parser = importlib.import_module(module).build_parser()
    assert parser.prog == f"python -m {command}"
    parsers = [parser] + [
        sub
        for action in parser._actions
        if isinstance(action, argparse._SubParsersAction)
        for sub in action.choices.values()
    ]
    for p in parsers:
        for action in p._actions:
            assert action.help, f"{module}: {action.option_strings or action.dest} has no help"
