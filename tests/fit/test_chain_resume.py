"""Resumable HDF5 chains: interrupt/kill and resume give the same chain; torn files are caught.

What is achieved: a resumed run is **bit-for-bit identical** to an uninterrupted run with
the same seed (the random state at every complete checkpoint is stored and restored).
"""

import subprocess
import sys
import textwrap

import emcee
import h5py
import numpy as np
import pytest

from invphys.fit import ChainFileError, MemoryChain, sample
from invphys.fit._params import Param
from invphys.io import ChainFile

PARAMS = {"a": Param(0.5), "b": Param(1.0, lower=0.0)}
INIT = {"a": 0.5, "b": 1.0}
KW = dict(params=PARAMS, walkers=8, ensembles=4, seed=3, checkpoint_every=50, progress=False)


def ll(v):
    return -0.5 * ((v["a"] - 1.0) ** 2 + ((v["b"] - 2.0) / 0.5) ** 2) - 0.1 * v["a"] * v["b"]


@pytest.fixture(scope="module")
def reference():
    """Uninterrupted 300-step run, no file."""
    return sample(ll, INIT, steps=300, **KW)


def _interrupt_at(n):
    def cb(step, coords):
        if step == n:
            raise KeyboardInterrupt

    return cb


def test_interrupt_then_resume_is_the_same_chain(tmp_path, reference):
    path = tmp_path / "chain.h5"
    with pytest.raises(KeyboardInterrupt):
        sample(ll, INIT, steps=300, backend=ChainFile(path), callback=_interrupt_at(130), **KW)
    with h5py.File(path, "r") as f:
        assert f["mcmc"].attrs["invphys_complete_steps"] == 100  # last complete checkpoint
        assert f["mcmc"]["chain"].shape[0] == 100
    r = sample(ll, INIT, steps=300, backend=ChainFile(path), **KW)
    assert r.chain.shape == reference.chain.shape
    assert np.array_equal(r.chain, reference.chain)  # one continuous chain, bit for bit
    assert np.array_equal(r.log_prob, reference.log_prob)
    assert any("resumed from the chain file's checkpoint at step 100" in w for w in r.warnings)
    # the file is an ordinary emcee HDF5 chain
    b = emcee.backends.HDFBackend(str(path), read_only=True)
    assert b.iteration == 300 and b.shape == (32, 2)


def test_interrupted_memory_chain_resumes_the_same_chain(reference):
    store = MemoryChain()
    with pytest.raises(KeyboardInterrupt):
        sample(ll, INIT, steps=300, backend=store, callback=_interrupt_at(130), **KW)
    assert store.iteration == 130  # emcee saved 130 steps; the checkpoint is at 100
    r = sample(ll, INIT, steps=300, backend=store, **KW)
    assert np.array_equal(r.chain, reference.chain)
    assert np.array_equal(r.log_prob, reference.log_prob)
    assert any("discarded 30 step(s)" in w for w in r.warnings)
    with pytest.raises(ChainFileError, match="walkers: file has 8, this call 10"):
        sample(ll, INIT, steps=400, backend=store, **{**KW, "walkers": 10})


def test_the_old_chain_path_keyword_says_what_replaced_it(tmp_path):
    with pytest.raises(TypeError, match=r"backend=invphys\.io\.ChainFile"):
        sample(ll, INIT, steps=10, chain_path=tmp_path / "c.h5", **KW)
    assert not (tmp_path / "c.h5").exists()


def test_a_bad_start_writes_no_file(tmp_path):
    path = tmp_path / "never.h5"
    with pytest.raises(ValueError, match="every starting point"):
        sample(lambda v: -np.inf * v["a"] ** 0, INIT, steps=10, backend=ChainFile(path), **KW)
    assert not path.exists()


def test_killed_process_resumes_the_same_chain(tmp_path, reference):
    path = tmp_path / "killed.h5"
    script = tmp_path / "run.py"
    script.write_text(
        textwrap.dedent(
            f"""
            import os, signal, jax
            jax.config.update("jax_enable_x64", True)
            import sys; sys.path.insert(0, {str(__import__("pathlib").Path(__file__).parent)!r})
            from test_chain_resume import ll, INIT, KW
            from invphys.fit._sample import sample
            from invphys.io import ChainFile

            def cb(step, coords):
                if step == 170:
                    os.kill(os.getpid(), signal.SIGKILL)

            sample(ll, INIT, steps=300, backend=ChainFile({str(path)!r}), callback=cb, **KW)
            """
        )
    )
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, timeout=300)
    assert proc.returncode == -9, proc.stderr.decode()[-2000:]
    r = sample(ll, INIT, steps=300, backend=ChainFile(path), **KW)
    assert np.array_equal(r.chain, reference.chain)


def test_extending_a_finished_chain(tmp_path, reference):
    path = tmp_path / "ext.h5"
    short = sample(ll, INIT, steps=200, backend=ChainFile(path), **KW)
    assert short.chain.shape[0] == 200
    longer = sample(ll, INIT, steps=300, backend=ChainFile(path), **KW)
    assert np.array_equal(longer.chain, reference.chain)
    again = sample(ll, INIT, steps=300, backend=ChainFile(path), **KW)  # nothing left to run
    assert np.array_equal(again.chain, reference.chain)


def test_steps_after_the_last_checkpoint_are_discarded(tmp_path, reference):
    path = tmp_path / "torn_tail.h5"
    sample(ll, INIT, steps=150, backend=ChainFile(path), **KW)
    with h5py.File(path, "a") as f:  # a flush that died after its data, before its marker
        g = f["mcmc"]
        g["chain"].resize(160, axis=0)
        g["log_prob"].resize(160, axis=0)
        g["chain"][150:] = 123.0
        g.attrs["iteration"] = 160
    r = sample(ll, INIT, steps=300, backend=ChainFile(path), **KW)
    assert np.array_equal(r.chain, reference.chain)
    assert any("discarded 10 step(s)" in w for w in r.warnings)


def test_truncated_file_is_reported(tmp_path):
    path = tmp_path / "trunc.h5"
    sample(ll, INIT, steps=100, backend=ChainFile(path), **KW)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(ChainFileError, match="cannot be read as HDF5|torn or damaged|torn"):
        sample(ll, INIT, steps=200, backend=ChainFile(path), **KW)


def test_corrupted_checkpoint_block_is_reported(tmp_path):
    path = tmp_path / "bad.h5"
    sample(ll, INIT, steps=100, backend=ChainFile(path), **KW)
    with h5py.File(path, "a") as f:
        f["mcmc"]["chain"][75, 0, 0] += 1e-9
    with pytest.raises(ChainFileError, match=r"steps 50–100 .* fail their checksum"):
        sample(ll, INIT, steps=200, backend=ChainFile(path), **KW)


def test_mismatched_settings_are_reported(tmp_path):
    path = tmp_path / "m.h5"
    sample(ll, INIT, steps=60, backend=ChainFile(path), **KW)
    with pytest.raises(ChainFileError, match="walkers: file has 8, this call 10"):
        sample(ll, INIT, steps=100, backend=ChainFile(path), **{**KW, "walkers": 10})
    other = {"a": Param(0.5), "c": Param(1.0, lower=0.0)}
    with pytest.raises(
        ChainFileError, match=r"free: file has \['a', 'b'\], this call \['a', 'c'\]"
    ):
        sample(
            lambda v: ll({"a": v["a"], "b": v["c"]}),
            {"a": 0.5, "c": 1.0},
            steps=100,
            backend=ChainFile(path),
            **{**KW, "params": other},
        )
    with pytest.raises(
        ChainFileError, match=r"params\['b'\]\.upper: file has None, this call 5\.0"
    ):
        sample(
            ll,
            INIT,
            steps=100,
            backend=ChainFile(path),
            **{**KW, "params": {"a": Param(0.5), "b": Param(1.0, 0.0, 5.0)}},
        )


def test_settings_tampering_and_foreign_files(tmp_path):
    path = tmp_path / "t.h5"
    sample(ll, INIT, steps=60, backend=ChainFile(path), **KW)
    with h5py.File(path, "a") as f:
        f["mcmc"].attrs["invphys_settings"] = f["mcmc"].attrs["invphys_settings"].replace("8", "9")
    with pytest.raises(ChainFileError, match="do not match their checksum"):
        sample(ll, INIT, steps=100, backend=ChainFile(path), **KW)
    foreign = tmp_path / "foreign.h5"
    with h5py.File(foreign, "w") as f:
        f["x"] = np.arange(3)
    with pytest.raises(ChainFileError, match="not an invphys chain file"):
        sample(ll, INIT, steps=100, backend=ChainFile(foreign), **KW)
    text = tmp_path / "text.h5"
    text.write_text("not hdf5")
    with pytest.raises(ChainFileError, match="cannot be read as HDF5"):
        sample(ll, INIT, steps=100, backend=ChainFile(text), **KW)
