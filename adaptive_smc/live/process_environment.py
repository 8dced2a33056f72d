"""Environment variables changed for a block of code and restored after it."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator, Mapping


@contextlib.contextmanager
def overridden_environment(values: Mapping[str, str | None]) -> Iterator[None]:
    """``os.environ`` with ``values`` inside the block (None: the variable unset), then each
    variable back to what it was (unset if it was). For settings a library reads from the
    environment at one call — rcl reads ``ROS_DOMAIN_ID`` and the discovery range at
    ``rclpy.init`` — without leaving them to the rest of the process."""
    saved = {key: os.environ.get(key) for key in values}
    try:
        _apply(values)
        yield
    finally:
        _apply(saved)


def _apply(values: Mapping[str, str | None]) -> None:
    """Set each variable of ``values`` in ``os.environ``, unset it where the value is None."""
    for key, value in values.items():
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value
