"""Helpers for the emulator tests: the real ur_rtde client against an emulator process.

Every ur_rtde object is built only after the emulator's ports answer (the
constructors block holding the GIL otherwise) and is always disconnected.
"""
from __future__ import annotations

import contextlib
import time

from breathless_kit.robot.emulator.process import ports_answer


@contextlib.contextmanager
def receive(host, *args):
    import rtde_receive

    assert ports_answer(host), f"emulator on {host} does not answer"
    r = rtde_receive.RTDEReceiveInterface(host, *args)
    try:
        yield r
    finally:
        r.disconnect()


@contextlib.contextmanager
def control(host, *args):
    import rtde_control

    assert ports_answer(host), f"emulator on {host} does not answer"
    c = rtde_control.RTDEControlInterface(host, *args)
    try:
        yield c
    finally:
        c.disconnect()


@contextlib.contextmanager
def dashboard(host):
    import dashboard_client

    assert ports_answer(host), f"emulator on {host} does not answer"
    d = dashboard_client.DashboardClient(host)
    d.connect()
    try:
        yield d
    finally:
        d.disconnect()


def wait_until(predicate, timeout=2.0, step=0.01):
    """Poll ``predicate()`` until true; return its last value."""
    end = time.monotonic() + timeout
    value = predicate()
    while not value and time.monotonic() < end:
        time.sleep(step)
        value = predicate()
    return value
