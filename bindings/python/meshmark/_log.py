"""The core's diagnostics (stage times, the embedder's loop, the reading's
registration) go to the ``logging`` module: logger ``"meshmark"``, level
DEBUG, one record per line. ``logging.getLogger("meshmark").setLevel(logging.DEBUG)``
with a handler shows them; ``set_log_callback(fn)`` sends them to ``fn``
instead, and ``set_log_callback(None)`` back to the logger."""

from __future__ import annotations

import atexit
import logging
from typing import Callable, Optional

from . import _core

logger = logging.getLogger("meshmark")


def _to_logger(message: str) -> None:
    logger.debug(message)


def set_log_callback(callback: Optional[Callable[[str], None]]) -> None:
    """The core's diagnostics to ``callback(message)``; None: to the "meshmark" logger."""
    if callback is not None and not callable(callback):
        raise TypeError("set_log_callback: callback must be callable or None")
    _core.set_log_callback(callback if callback is not None else _to_logger)


set_log_callback(None)
# The callback holds a Python object: cleared before the interpreter goes.
atexit.register(_core.set_log_callback, None)
