"""Qt-free job functions for the worker-process tests (the child imports them by module path)."""

import os
import time


def echo(emit, value, times=1):
    for k in range(times):
        emit("step", (k, value))
    return value


def slow_steps(emit, value, steps=50, seconds=0.02):
    for k in range(steps):
        time.sleep(seconds)
        emit("step", (k, value))
    return value


def wait_for_cancel(emit, cancel, seconds=30.0):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        cancel.raise_if_cancelled()
        time.sleep(0.01)
    return "not cancelled"


def length_of(emit, value):
    return len(value)


def crash(emit):
    os._exit(3)


def fail(emit):
    raise ValueError("a bug in a job")


def touch(emit, path):
    with open(path, "w") as f:
        f.write("ran")
    return path


def identity(emit, value):
    return value
