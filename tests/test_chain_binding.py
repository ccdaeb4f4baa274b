"""A result folder's chain.h5 belongs to one run: its settings, its input files and the code.

Rerunning into the same folder after the weather log changed used to continue the old chain
silently (exit 0, the old posterior). Now the command refuses before fitting anything, with
exit status 2 and what changed, and ``--restart`` starts a new chain.
"""

import json
import re
import shutil
from pathlib import Path

import h5py
import pytest

from invphys import cli, load_run
from invphys.fit import ChainFileError
from invphys.workflow import chain_binding, check_chain, code_fingerprint

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "your-own-csv"

pytestmark = pytest.mark.slow


def _run_folder(tmp_path: Path, steps: int) -> Path:
    d = tmp_path / "run"
    if not d.exists():
        shutil.copytree(EXAMPLE, d)
    text = (d / "run.toml").read_text()
    text = re.sub(r"(?ms)^\[mcmc\].*?(?=^\[output\])", "", text)
    text = text.replace(
        "[output]",
        f"[mcmc]\nenabled = true\nwalkers = 10\nsteps = {steps}\nensembles = 2\nseed = 0\n\n[output]",
    )
    (d / "run.toml").write_text(text)
    return d


def _fit(d: Path, *extra: str) -> int:
    return cli.main(["fit", str(d / "run.toml"), "--out", str(d / "out"), "--quiet", *extra])


def test_a_changed_log_is_refused_before_fitting_and_restart_starts_again(tmp_path, capsys):
    d = _run_folder(tmp_path, steps=30)
    assert _fit(d) == 0
    chain = d / "out" / "chain.h5"
    with h5py.File(chain, "r") as f:
        stored = json.loads(f["mcmc"].attrs["invphys_binding"])
    assert stored["run_sha256"] and stored["code"] == code_fingerprint()
    assert set(stored["inputs"]) == {"log:weather", "log:surface"}
    assert set(stored["scales"]) == {"radiometer"}  # the noise scale the σ prior is centred on
    before = {p: p.stat().st_mtime_ns for p in (d / "out").rglob("*") if p.is_file()}
    capsys.readouterr()

    # the weather log changes (one air temperature, by 0.1 K)
    w = d / "weather.csv"
    lines = w.read_text().splitlines()
    i = next(k for k, line in enumerate(lines) if line and line[0].isdigit())
    cells = lines[i].split(",")
    head = lines[[k for k, line in enumerate(lines) if "T_air_C" in line][0]].split(",")
    j = head.index("T_air_C")
    cells[j] = f"{float(cells[j]) + 0.1:.3f}"
    lines[i] = ",".join(cells)
    w.write_text("\n".join(lines) + "\n")

    assert _fit(d) == 2
    err = capsys.readouterr().err
    assert "chain.h5 belongs to another run (the log 'weather' changed)" in err
    assert "--restart" in err and "Traceback" not in err
    after = {p: p.stat().st_mtime_ns for p in (d / "out").rglob("*") if p.is_file()}
    assert after == before  # refused before anything was fitted or written

    assert _fit(d, "--restart") == 0
    with h5py.File(chain, "r") as f:
        new = json.loads(f["mcmc"].attrs["invphys_binding"])
        assert f["mcmc"].attrs["invphys_complete_steps"] == 30
    assert new["inputs"]["log:weather"] != stored["inputs"]["log:weather"]
    assert new["inputs"]["log:surface"] == stored["inputs"]["log:surface"]

    # other settings in the run file: refused up front too (no fit needed to tell)
    d = _run_folder(tmp_path, steps=40)
    with pytest.raises(ChainFileError, match="the run file's settings changed"):
        check_chain(load_run(d / "run.toml"), d / "out")


def test_the_binding_names_every_input_and_the_code():
    run = load_run(EXAMPLE / "run.toml")
    b = chain_binding(run)
    assert b["run_sha256"] == run.run_sha256
    assert b["inputs"] == {i.role: i.sha256 for i in run.inputs if i.role != "run"}
    assert re.fullmatch(r"[0-9a-f]{64}", b["code"])
