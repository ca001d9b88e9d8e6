"""SIGTERM as a request: a training stops at its next step and saves, instead of raising where the signal lands."""

from __future__ import annotations

import signal
from types import FrameType
from typing import Any

__all__ = ["StopRequest", "stop_callback"]


class StopRequest:
    """While open, a SIGTERM sets :attr:`requested`; the training loop checks it between steps.

    A handler that raised ``KeyboardInterrupt`` could land inside a lazy import (torch's, on the
    first validation), leaving a half-initialised module that the final save then failed on. A
    flag read at a step boundary stops the run where its state is whole. Ctrl-C still raises.
    """

    def __init__(self) -> None:
        self.requested = False
        self._previous: Any = None

    def __enter__(self) -> StopRequest:
        self._previous = signal.signal(signal.SIGTERM, self._request)
        return self

    def __exit__(self, *exc: object) -> None:
        signal.signal(signal.SIGTERM, self._previous)

    def _request(self, signum: int, frame: FrameType | None) -> None:
        self.requested = True


def stop_callback(request: StopRequest) -> Any:
    """An SB3 callback that ends ``learn`` at the first env step after ``request`` is made."""
    from stable_baselines3.common.callbacks import BaseCallback

    class StopOnRequest(BaseCallback):
        def _on_step(self) -> bool:
            return not request.requested

    return StopOnRequest()
