"""The command's CPU devices: one per usable core unless limited (``--threads``,
``INVPHYS_THREADS``) or already chosen by the user (``XLA_FLAGS``); importing invphys does
not start JAX's backend, so the command can still choose. Each case is a fresh interpreter
(the count is read once, when JAX starts its CPU backend)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

SRC = str(Path(__file__).resolve().parents[1] / "src")

PROBE = (
    "import sys, os\n"
    "import invphys, invphys.cli\n"
    "import jax\n"
    # host_devices returns the count only where JAX accepted it: its backend had not started
    "n = invphys.cli.host_devices(None if sys.argv[1] == '-' else int(sys.argv[1]))\n"
    "print(n, len(jax.devices()))\n"
)


def _probe(arg: str, **env_extra) -> str:
    env = {**os.environ, "PYTHONPATH": SRC}
    for k in ("XLA_FLAGS", "JAX_NUM_CPU_DEVICES", "INVPHYS_THREADS"):
        env.pop(k, None)
    env.update(env_extra)
    r = subprocess.run(
        [sys.executable, "-c", PROBE, arg], capture_output=True, text=True, timeout=120, env=env
    )
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout.strip().splitlines()[-1]


def test_one_device_per_usable_core_by_default():
    cores = len(os.sched_getaffinity(0))
    assert _probe("-") == f"{cores} {cores}"


def test_threads_and_environment_limit_it():
    assert _probe("-", INVPHYS_THREADS="3") == "3 3"
    assert _probe("1", INVPHYS_THREADS="3") == "1 1"  # the option wins


def test_a_device_count_in_xla_flags_is_left_alone():
    flags = "--xla_force_host_platform_device_count=3"
    assert _probe("2", XLA_FLAGS=flags) == "None 3"


def test_bad_threads_are_usage_errors(capsys):
    from invphys.cli import build_parser

    with pytest.raises(SystemExit):
        build_parser().parse_args(["fit-pixels", "run.toml", "--threads", "0"])
    assert "positive integer" in capsys.readouterr().err
