"""The chain file: an emcee HDF5 chain with invphys checkpoints, resumable after a kill.

:class:`ChainFile` is the :class:`invphys.fit.ChainStore` that ``invphys fit`` gives
:func:`invphys.fit.sample` (``chain.h5`` in the result folder). The layout is emcee's
:class:`~emcee.backends.HDFBackend` (group ``"mcmc"``: ``chain``, ``log_prob``,
``accepted``, ``iteration``), so emcee reads it as is; invphys adds, in the group's
attributes and one dataset:

- ``invphys_initial``: the walkers' starting points (unconstrained);
- ``invphys_settings`` (JSON) and its SHA-256: the sampler settings the chain was drawn with;
- the *complete checkpoint* marker, written last in every flush: ``invphys_complete_steps``,
  the random state at that step (``invphys_rng_*``, and emcee's own ``random_state_*``),
  ``invphys_block_start`` and the SHA-256 of the rows of that flush.

Steps are buffered in memory and written in one flush per checkpoint. A process killed during
a flush leaves the previous marker, so the next run discards the torn rows and continues from
the last complete checkpoint; a damaged or foreign file, or one written with other settings,
raises :class:`~invphys.fit.ChainFileError` before anything is written.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping
from typing import Any

import h5py
import numpy as np
from emcee.backends import HDFBackend

from ..fit._chain import ChainFileError, ChainStore, Checkpoint, settings_differences

__all__ = ["ChainFile"]

_FORMAT = 1
_GROUP = "mcmc"


def _sha(*arrays) -> str:
    h = hashlib.sha256()
    for a in arrays:
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def _settings_json(settings: Mapping[str, Any]) -> str:
    return json.dumps(settings, sort_keys=True, separators=(",", ":"))


def _member(parent, name: str, kind: type):
    """``parent[name]`` when it is an HDF5 ``kind`` (Group or Dataset), else a KeyError."""
    x = parent[name]
    if not isinstance(x, kind):
        raise KeyError(f"{name!r} is not an HDF5 {kind.__name__}")
    return x


def _int(value) -> int:
    """An HDF5 attribute read as an int (h5py types attributes loosely)."""
    return int(np.asarray(value).item())


def _rng_to_attrs(g, state, prefix="invphys_rng_"):
    _name, keys, pos, has_gauss, cached = state
    g.attrs[prefix + "keys"] = np.asarray(keys, dtype=np.uint32)
    g.attrs[prefix + "pos"] = int(pos)
    g.attrs[prefix + "has_gauss"] = int(has_gauss)
    g.attrs[prefix + "cached"] = float(cached)
    # emcee's own copy, so emcee.backends.HDFBackend readers see the same state
    for i, v in enumerate(state):
        g.attrs[f"random_state_{i}"] = v


def _rng_from_attrs(g, prefix="invphys_rng_"):
    return (
        "MT19937",
        np.asarray(g.attrs[prefix + "keys"], dtype=np.uint32),
        int(g.attrs[prefix + "pos"]),
        int(g.attrs[prefix + "has_gauss"]),
        float(g.attrs[prefix + "cached"]),
    )


class ChainFile(ChainStore, HDFBackend):
    """An HDF5 chain file that :func:`invphys.fit.sample` writes and resumes.

    Parameters
    ----------
    path
        The file. If it exists, :func:`~invphys.fit.sample` checks it and continues from its
        last complete checkpoint; if not, it is created when sampling starts (not before the
        starting points are checked).
    binding
        What the chain belongs to beyond the sampler settings (``invphys fit`` stores the
        run's ``run_sha256``, every input file's SHA-256, the fitted noise scales and the
        code's fingerprint): a JSON-able dict written with a new chain; an existing file
        whose binding differs raises :class:`~invphys.fit.ChainFileError`. ``None``: not
        checked.

    Examples
    --------
    >>> import tempfile, pathlib, jax
    >>> jax.config.update("jax_enable_x64", True)
    >>> from invphys.fit import Param, sample
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "chain.h5"
    >>> kw = dict(params={"mu": Param(0.0)}, walkers=4, checkpoint_every=50)
    >>> first = sample(lambda v: -0.5 * v["mu"] ** 2, {"mu": 0.0}, steps=100,
    ...                backend=ChainFile(path), **kw)
    >>> more = sample(lambda v: -0.5 * v["mu"] ** 2, {"mu": 0.0}, steps=150,
    ...               backend=ChainFile(path), **kw)   # continues the same chain
    >>> bool((more.chain[:100] == first.chain).all()), more.chain.shape[0]
    (True, 150)
    """

    def __init__(self, path: str | os.PathLike, binding: Mapping[str, Any] | None = None) -> None:
        super().__init__(os.fspath(path), name=_GROUP)
        self.path = os.fspath(path)
        self.binding = None if binding is None else json.loads(_settings_json(binding))
        self._coords: list[np.ndarray] = []
        self._lp: list[np.ndarray] = []
        self._acc: np.ndarray | None = None

    @property
    def location(self) -> str:
        return f"chain file {self.path!r}"

    def __repr__(self) -> str:
        return f"ChainFile({self.path!r})"

    # -- emcee's backend interface: buffer the steps between checkpoints ------------------
    def grow(self, ngrow, blobs):
        if blobs is not None:
            raise ValueError("log_prob blobs are not supported")

    def save_step(self, state, accepted):
        self._coords.append(np.array(state.coords, dtype=float))
        self._lp.append(np.array(state.log_prob, dtype=float))
        acc = np.asarray(accepted, dtype=float)
        self._acc = acc if self._acc is None else self._acc + acc

    # -- checkpoints ----------------------------------------------------------------------
    def start(self, nwalkers, ndim, initial, random_state, settings) -> None:
        text = _settings_json(settings)
        self.reset(nwalkers, ndim)
        with self.open("a") as f:
            g: h5py.Group = _member(f, self.name, h5py.Group)
            g.create_dataset("invphys_initial", data=np.asarray(initial, dtype=float))
            g.attrs["invphys_format"] = _FORMAT
            g.attrs["invphys_settings"] = text
            g.attrs["invphys_settings_sha256"] = hashlib.sha256(text.encode()).hexdigest()
            g.attrs["invphys_block_start"] = 0
            g.attrs["invphys_block_sha256"] = _sha(np.asarray(initial, dtype=float))
            if self.binding is not None:
                g.attrs["invphys_binding"] = _settings_json(self.binding)
            _rng_to_attrs(g, random_state)
            g.attrs["invphys_complete_steps"] = 0

    def rewind(self, checkpoint: Checkpoint) -> None:
        self._coords, self._lp, self._acc = [], [], None
        with self.open("a") as f:
            f[self.name].attrs["iteration"] = checkpoint.complete

    def checkpoint(self, random_state: Any) -> None:
        """Write the buffered steps, then the complete-checkpoint marker (last)."""
        if not self._coords:
            return
        c, lp = np.stack(self._coords), np.stack(self._lp)
        with self.open("a") as f:
            g: h5py.Group = _member(f, self.name, h5py.Group)
            chain: h5py.Dataset = _member(g, "chain", h5py.Dataset)
            log_prob: h5py.Dataset = _member(g, "log_prob", h5py.Dataset)
            accepted: h5py.Dataset = _member(g, "accepted", h5py.Dataset)
            start = _int(g.attrs["invphys_complete_steps"])
            stop = start + c.shape[0]
            chain.resize(stop, axis=0)
            log_prob.resize(stop, axis=0)
            chain[start:stop] = c
            log_prob[start:stop] = lp
            accepted[:] = accepted[:] + self._acc
            g.attrs["iteration"] = stop
            f.flush()
            # the marker: written after the data, so a torn flush leaves the old one
            g.attrs["invphys_block_start"] = start
            g.attrs["invphys_block_sha256"] = _sha(c, lp)
            _rng_to_attrs(g, random_state)
            g.attrs["invphys_complete_steps"] = stop
            f.flush()
        self._coords, self._lp, self._acc = [], [], None

    def stored(self) -> tuple[dict | None, dict] | None:
        """``(binding, settings)`` as stored in the file; ``None`` if there is no file.

        Raises :class:`~invphys.fit.ChainFileError` when the file is not a readable invphys
        chain. The binding is ``None`` for a chain written without one.
        """
        if not os.path.exists(self.path):
            return None
        with self._open_checked() as f:
            g = f[_GROUP]
            try:
                settings = json.loads(str(g.attrs["invphys_settings"]))
                text = g.attrs.get("invphys_binding")
                return (None if text is None else json.loads(str(text))), settings
            except (KeyError, OSError, ValueError, TypeError) as e:
                raise ChainFileError(
                    f"{self.location} is torn or damaged ({type(e).__name__}: {e}); delete it "
                    "or pass another chain file"
                ) from None

    def _open_checked(self):
        where = self.location
        try:
            f = h5py.File(self.path, "r")
        except OSError as e:
            raise ChainFileError(
                f"{where} cannot be read as HDF5 (truncated or damaged: {e}); delete it, or "
                "pass another chain file to start a new chain"
            ) from None
        if _GROUP not in f or "invphys_format" not in f[_GROUP].attrs:
            f.close()
            raise ChainFileError(
                f"{self.path!r} is not an invphys chain file (no 'mcmc' group with an "
                "invphys checkpoint marker); pass another chain file"
            )
        return f

    def resume(self, settings: Mapping[str, Any]) -> Checkpoint | None:
        """Check the file; its last complete checkpoint (``None`` if there is no file)."""
        if not os.path.exists(self.path):
            return None
        where = self.location
        if self.binding is not None:
            stored = self.stored()
            binding = None if stored is None else stored[0]
            if binding != self.binding:
                diffs = settings_differences(binding or {}, self.binding)
                raise ChainFileError(
                    f"{where} belongs to another run or model ("
                    + "; ".join(diffs)
                    + "); delete it or pass another chain file"
                )
        with self._open_checked() as f:
            try:
                return self._checkpoint_of(f[_GROUP], settings)
            except ChainFileError:
                raise
            except (KeyError, OSError, ValueError, TypeError) as e:
                raise ChainFileError(
                    f"{where} is torn or damaged ({type(e).__name__}: {e}); delete it or "
                    "pass another chain file"
                ) from None

    def _checkpoint_of(self, g: Any, settings: Mapping[str, Any]) -> Checkpoint:
        where = self.location
        stored_json = str(g.attrs["invphys_settings"])
        if hashlib.sha256(stored_json.encode()).hexdigest() != g.attrs["invphys_settings_sha256"]:
            raise ChainFileError(
                f"{where}: the stored settings do not match their checksum (the file is "
                "damaged); delete it or pass another chain file"
            )
        diffs = settings_differences(json.loads(stored_json), json.loads(_settings_json(settings)))
        if diffs:
            raise ChainFileError(
                f"{where} was written with other settings, so it cannot be continued: "
                + "; ".join(diffs)
                + ". Call sample() with the file's settings, or pass another chain file to "
                "start a new chain"
            )
        complete = int(g.attrs["invphys_complete_steps"])
        written = int(g.attrs["iteration"])
        n_rows = g["chain"].shape[0]
        initial = np.asarray(g["invphys_initial"][...])
        if n_rows < complete or g["log_prob"].shape[0] < complete:
            raise ChainFileError(
                f"{where} is torn: its checkpoint marker says {complete} complete steps but "
                f"it holds {n_rows}; delete it or pass another chain file"
            )
        start = int(g.attrs["invphys_block_start"])
        if complete > 0:
            block = (g["chain"][start:complete], g["log_prob"][start:complete])
            last_coords = np.asarray(g["chain"][complete - 1])
            last_lp = np.asarray(g["log_prob"][complete - 1])
        else:
            block, last_coords, last_lp = (initial,), initial, None
        if _sha(*block) != g.attrs["invphys_block_sha256"]:
            raise ChainFileError(
                f"{where} is torn: the steps {start}–{complete} of its last complete "
                "checkpoint fail their checksum; delete it or pass another chain file"
            )
        return Checkpoint(complete, written, initial, last_coords, last_lp, _rng_from_attrs(g))
