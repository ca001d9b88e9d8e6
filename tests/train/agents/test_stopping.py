"""SIGTERM as a stop request: no exception where it lands, a stop at the next step, a run that resumes."""

import json
import os
import signal

from train.agents.sb3 import TrainArgs, train
from train.agents.stopping import StopRequest


def test_sigterm_sets_the_request_without_raising_and_the_handler_is_restored():
    before = signal.getsignal(signal.SIGTERM)
    with StopRequest() as stop:
        os.kill(os.getpid(), signal.SIGTERM)
        reached = True  # a handler that raised would not get here
        assert stop.requested and reached
    assert signal.getsignal(signal.SIGTERM) is before


def test_a_sigterm_mid_training_stops_at_the_next_step_saves_and_resumes(tmp_path, monkeypatch, tiny_ppo):
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList

    sent = {"at": None, "went_on": False}

    class TerminateOnce(BaseCallback):
        def _on_step(self) -> bool:
            if sent["at"] is None and self.num_timesteps >= 160:
                sent["at"] = self.num_timesteps
                os.kill(os.getpid(), signal.SIGTERM)
                sent["went_on"] = True  # the signal raised nothing inside this step
            return True

    learn = PPO.learn

    def learn_under_sigterm(self, total_timesteps, callback=None, **kwargs):
        return learn(self, total_timesteps, callback=CallbackList([TerminateOnce(), callback]), **kwargs)

    monkeypatch.setattr(PPO, "learn", learn_under_sigterm)
    args = TrainArgs("ppo", "HypersonicSensorFault-v0", 512, 0, out=str(tmp_path / "run"), eval_freq=0,
                     checkpoint_freq=128, progress_bar=False)  # fmt: skip
    out = train(args)
    saved = json.loads((out / "config.json").read_text())["num_timesteps"]
    assert sent["went_on"] and saved == sent["at"]  # stopped in the step the signal came in, not at the rollout's end
    assert (out / "checkpoints" / f"model_{saved}_steps.zip").is_file() and (out / "model.zip").is_file()
    args.resume = True
    monkeypatch.setattr(PPO, "learn", learn)
    train(args)
    assert json.loads((out / "config.json").read_text())["num_timesteps"] >= 512
