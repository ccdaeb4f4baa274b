"""Where :func:`~invphys.fit.sample` keeps its chain: the storage interface, and one in memory.

:func:`~invphys.fit.sample` reads and writes no files. Its chain goes to a *chain store*, an
emcee backend (:class:`emcee.backends.Backend`) that also keeps **checkpoints**: the number of
complete steps, the random state at that step and the sampler settings the chain was drawn
with. The caller chooses the store:

- ``None`` (the default): a fresh :class:`MemoryChain`, gone when the call returns;
- a :class:`MemoryChain` kept by the caller: a run interrupted by an exception continues, on
  the next call with the same store and settings, from its last complete checkpoint;
- :class:`invphys.io.ChainFile`: the same on disk (emcee's HDF5 layout), so a killed process
  resumes where it stopped.

A store that holds a chain drawn with other settings raises :class:`ChainFileError`, naming
each setting that differs.
"""

from __future__ import annotations

import abc
from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np
from emcee.backends import Backend

__all__ = [
    "ChainFileError",
    "ChainStore",
    "Checkpoint",
    "MemoryChain",
    "settings_differences",
]


class ChainFileError(ValueError):
    """A chain store cannot be continued: damaged, torn, foreign, or other settings."""


class Checkpoint(NamedTuple):
    """The last complete checkpoint of a stored chain (what :func:`sample` continues from)."""

    complete: int
    """Steps up to and including the last complete checkpoint."""
    written: int
    """Steps written in all (``≥ complete``; those after the checkpoint are discarded)."""
    initial: np.ndarray
    """The walkers' starting points, shape ``(walkers × ensembles, n_free)``, unconstrained."""
    coords: np.ndarray
    """The walkers at step ``complete`` (``initial`` when it is 0)."""
    log_prob: np.ndarray | None
    """Their log-probabilities (``None`` at step 0: evaluated again)."""
    random_state: Any
    """NumPy's ``RandomState.get_state()`` at step ``complete`` (a tuple)."""


def _flatten(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"params": {"b": {"upper": 5}}}`` → ``{"params['b'].upper": 5}`` (for messages)."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        key = f"{prefix}[{k!r}]" if prefix == "params" else (f"{prefix}.{k}" if prefix else k)
        if isinstance(v, Mapping):
            out.update(_flatten(v, key))
        else:
            out[key] = v
    return out


def settings_differences(stored: Mapping[str, Any], current: Mapping[str, Any]) -> list[str]:
    """One phrase per setting that differs: ``"walkers: file has 8, this call 10"``.

    Examples
    --------
    >>> settings_differences({"walkers": 8, "params": {"b": {"upper": None}}},
    ...                      {"walkers": 10, "params": {"b": {"upper": 5.0}}})
    ["params['b'].upper: file has None, this call 5.0", 'walkers: file has 8, this call 10']
    """
    a, b = _flatten(stored), _flatten(current)
    return [
        f"{k}: file has {a.get(k)!r}, this call {b.get(k)!r}"
        for k in sorted(set(a) | set(b))
        if a.get(k) != b.get(k)
    ]


class ChainStore(Backend, metaclass=abc.ABCMeta):
    """Storage of a chain for :func:`~invphys.fit.sample`: an emcee backend with checkpoints.

    emcee writes every step through the backend interface (``reset``, ``grow``,
    ``save_step``, ``get_chain``, ...); :func:`sample` calls the four methods below around it.
    A store may buffer the steps between checkpoints; after a failure it must hand back the
    last complete checkpoint, never a step after it.
    """

    @property
    @abc.abstractmethod
    def location(self) -> str:
        """What the store is, for messages and the result's settings (e.g. the file's path)."""

    @abc.abstractmethod
    def resume(self, settings: Mapping[str, Any]) -> Checkpoint | None:
        """The last complete checkpoint, or ``None`` when the store holds no chain yet.

        Raises :class:`ChainFileError` when the stored chain was drawn with other
        ``settings`` (a JSON-able dict), or cannot be read. Changes nothing.
        """

    @abc.abstractmethod
    def start(
        self,
        nwalkers: int,
        ndim: int,
        initial: np.ndarray,
        random_state: Any,
        settings: Mapping[str, Any],
    ) -> None:
        """Begin a new chain at ``initial`` (step 0 is its first complete checkpoint)."""

    @abc.abstractmethod
    def rewind(self, checkpoint: Checkpoint) -> None:
        """Drop the steps written after ``checkpoint`` (the next step written follows it)."""

    @abc.abstractmethod
    def checkpoint(self, random_state: Any) -> None:
        """Make every step saved so far durable, with the random state after the last one."""


class MemoryChain(ChainStore):
    """A chain in memory (emcee's :class:`~emcee.backends.Backend`) with checkpoints.

    Keep one and pass it again to continue a run that an exception (e.g. from the
    ``callback``, or ``KeyboardInterrupt``) stopped: the steps after the last checkpoint are
    dropped and the chain goes on from there, bit for bit as if never stopped.

    Examples
    --------
    >>> import jax
    >>> jax.config.update("jax_enable_x64", True)
    >>> from invphys.fit import Param, sample
    >>> store = MemoryChain()
    >>> def stop_at_70(step, coords):
    ...     if step == 70:
    ...         raise KeyboardInterrupt
    >>> kw = dict(params={"mu": Param(0.0)}, walkers=4, checkpoint_every=50, backend=store)
    >>> try:
    ...     sample(lambda v: -0.5 * v["mu"] ** 2, {"mu": 0.0}, steps=100, callback=stop_at_70,
    ...            **kw)
    ... except KeyboardInterrupt:
    ...     pass
    >>> store.resume(store.settings).complete
    50
    >>> post = sample(lambda v: -0.5 * v["mu"] ** 2, {"mu": 0.0}, steps=100, **kw)
    >>> post.chain.shape[0], [w for w in post.warnings if w.startswith("resumed")]
    (100, ["resumed from the chain file's checkpoint at step 50"])
    """

    def __init__(self) -> None:
        super().__init__()
        self.settings: Mapping[str, Any] | None = None
        self._complete = 0
        self._initial: np.ndarray | None = None
        self._random_state: Any = None

    @property
    def location(self) -> str:
        return "the in-memory chain"

    def resume(self, settings: Mapping[str, Any]) -> Checkpoint | None:
        if self.settings is None or self._initial is None or self._random_state is None:
            return None
        diffs = settings_differences(self.settings, settings)
        if diffs:
            raise ChainFileError(
                f"{self.location} was drawn with other settings, so it cannot be continued: "
                + "; ".join(diffs)
                + ". Call sample() with its settings, or pass a new MemoryChain"
            )
        k = self._complete
        return Checkpoint(
            complete=k,
            written=int(self.iteration),
            initial=self._initial,
            coords=self._initial if k == 0 else np.array(self.chain[k - 1]),
            log_prob=None if k == 0 else np.array(self.log_prob[k - 1]),
            random_state=self._random_state,
        )

    def start(self, nwalkers, ndim, initial, random_state, settings) -> None:
        self.reset(nwalkers, ndim)
        self.settings = dict(settings)
        self._initial = np.array(initial, dtype=float)
        self._random_state = random_state
        self._complete = 0

    def rewind(self, checkpoint: Checkpoint) -> None:
        self.iteration = checkpoint.complete
        self.random_state = checkpoint.random_state

    def checkpoint(self, random_state: Any) -> None:
        self._complete = int(self.iteration)
        self._random_state = random_state
