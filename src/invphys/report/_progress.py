"""Progress bars for long work, drawn by the caller (the inference layer prints nothing)."""

from __future__ import annotations

from typing import Any

__all__ = ["progress_bar"]


class _Bar:
    """``bar(done, total)``: a lazily opened tqdm bar; closes itself at ``done == total``."""

    def __init__(self, desc: str, unit: str, **tqdm_kw: Any) -> None:
        self.desc, self.unit, self.kw = desc, unit, tqdm_kw
        self._bar: Any = None

    def __call__(self, done: int, total: int) -> None:
        if self._bar is None:
            from tqdm.auto import tqdm

            self._bar = tqdm(total=total, initial=done, desc=self.desc, unit=self.unit, **self.kw)
        else:
            if total != self._bar.total:
                self._bar.total = total
            self._bar.update(done - self._bar.n)
        if done >= total:
            self.close()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self) -> _Bar:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def progress_bar(desc: str = "invphys.fit.sample", unit: str = "step", **tqdm_kw: Any) -> _Bar:
    """A tqdm progress bar to pass as ``progress=`` to :func:`invphys.fit.sample`.

    The bar opens at the first call ``bar(done, total)`` (at ``done`` for a resumed chain),
    follows each later one and closes when ``done`` reaches ``total``; use it as a context
    manager to close it also when the run stops early. Extra keywords go to
    :class:`tqdm.tqdm` (e.g. ``file=``, ``disable=``).

    Examples
    --------
    >>> import io
    >>> buf = io.StringIO()
    >>> with progress_bar("demo", file=buf) as bar:
    ...     for i in range(4):
    ...         bar(i, 3)
    >>> "demo" in buf.getvalue() and "3/3" in buf.getvalue()
    True
    """
    return _Bar(desc, unit, **tqdm_kw)
