"""invphys imports ArviZ so that two processes importing it at once both succeed.

ArviZ 0.x writes a once-a-day stamp file on its first import of the day (a temporary file,
then a rename); when two processes do it at the same moment, one rename finds its
temporary file gone and that process's ``import arviz`` raises ``FileNotFoundError`` (seen
in a full test run with two xdist workers). Each case runs in a fresh interpreter with an
empty cache folder, so the stamp is written in it.
"""

import os
import subprocess
import sys

SCRIPT = r"""
import pathlib, sys
calls = {"n": 0}
real = pathlib.Path.replace
def replace(self, target):
    calls["n"] += 1
    if calls["n"] == 1:  # the other process renamed the shared temporary file first
        raise FileNotFoundError(2, "No such file or directory", str(self))
    return real(self, target)
pathlib.Path.replace = replace
from invphys.fit._diagnostics import _arviz
az = _arviz()
print(calls["n"], az.__name__, hasattr(az, "ess"))
"""


def _run(tmp_path, code):
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path)}
    return subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300
    )


def test_the_lost_race_is_retried(tmp_path):
    out = _run(tmp_path, SCRIPT)
    assert out.returncode == 0, out.stderr[-2000:]
    n, name, has_ess = out.stdout.split()
    # the first import lost the race; the retry wrote the stamp and returned ArviZ
    assert int(n) == 2 and name == "arviz" and has_ess == "True"
    assert (tmp_path / "arviz" / "daily_warning").exists()


def test_plain_import_loses_the_same_race(tmp_path):
    """The failure the retry exists for: a bare ``import arviz`` under the same race."""
    code = SCRIPT.replace(
        "from invphys.fit._diagnostics import _arviz\naz = _arviz()", "import arviz as az"
    )
    out = _run(tmp_path, code)
    assert out.returncode != 0 and "FileNotFoundError" in out.stderr
