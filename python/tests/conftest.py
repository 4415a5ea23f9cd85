"""Shared helpers of the Python package's tests.

Run them with `python -m pytest` from the repository's root after `pip install .` (the README's
test command does both; `.ci/run` runs it in a fresh virtual environment). Tests that compare
against the Rust crates build those with cargo; where cargo is missing they are skipped, except
under CI (the `CI` environment variable), where a skip would hide a failure.
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"


@pytest.fixture
def interrupt_after():
    """`interrupt_after(seconds)` sends this process SIGINT (Ctrl-C) after `seconds`, with
    Python's own SIGINT handler installed for the test and the previous one restored after it.
    A process started in the background by a non-interactive shell inherits SIGINT ignored:
    then no KeyboardInterrupt would come, and the long run the test interrupts would go on
    (an unbounded ode45 grew to 24 GB that way)."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timers = []

    def start(seconds: float) -> None:
        t = threading.Timer(seconds, lambda: os.kill(os.getpid(), signal.SIGINT))
        t.start()
        timers.append(t)

    try:
        yield start
    finally:
        for t in timers:
            t.cancel()
        signal.signal(signal.SIGINT, previous)


def need(condition: bool, why: str) -> None:
    """Skip unless `condition`; under CI, fail instead."""
    if condition:
        return
    if os.environ.get("CI"):
        pytest.fail(f"{why} (CI is set: this test must run)")
    pytest.skip(why)


def cargo_run(*args: str, capture: bool = True) -> str:
    """`cargo run -q --release ARGS` at the repository's root; its stdout."""
    need(shutil.which("cargo") is not None, "cargo is not installed")
    r = subprocess.run(
        ["cargo", "run", "-q", "--release", *args],
        cwd=ROOT,
        check=True,
        stdout=subprocess.PIPE if capture else None,
        text=True,
    )
    return r.stdout if capture else ""


@pytest.fixture(scope="session")
def matlab_cases():
    """The ode45 MATLAB cases as the Rust solver computes them (bits of every number)."""
    out = cargo_run("-p", "quadsim-ode", "--example", "matlab_cases")
    return json.loads(out)["cases"]


def quadsim_command() -> str:
    """The `quadsim` console script this package installed (beside this interpreter, as in a
    virtual environment, else on PATH)."""
    beside = Path(sys.executable).parent / "quadsim"
    exe = str(beside) if beside.exists() else shutil.which("quadsim")
    need(exe is not None, "the quadsim console script is not installed")
    return exe
