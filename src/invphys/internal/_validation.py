"""Concrete-value checks for the non-jitted public entry points.

Each check is a no-op when its argument is a JAX tracer (inside ``jit``, ``vmap`` or
``grad``): value checks belong at the edges, and compiled code never raises on values
(a traced value has no value to check). Outside a trace they raise :class:`ValueError` naming the argument,
what was expected and what was found.
"""

from __future__ import annotations

import jax
import jax.core  # jax imports it, but pyright only sees submodules imported by name
import numpy as np


def _concrete(x):
    """Return ``x`` as a NumPy array, or ``None`` when it is a tracer."""
    if isinstance(x, jax.core.Tracer):
        return None
    try:
        return np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        return None


def _describe(bad: np.ndarray) -> str:
    flat = np.ravel(bad)
    shown = ", ".join(f"{v:g}" for v in flat[:3])
    more = f" (and {flat.size - 3} more)" if flat.size > 3 else ""
    return shown + more


def check_in_range(x, name: str, lower: float, upper: float, unit: str = "") -> None:
    """Raise ``ValueError`` if a concrete ``x`` has values outside ``[lower, upper]``.

    NaN values are not range errors (missing data are handled by the callers' NaN
    policies); infinities are.
    """
    a = _concrete(x)
    if a is None:
        return
    bad = a[(a < lower) | (a > upper)]
    if bad.size:
        u = f" {unit}" if unit else ""
        raise ValueError(f"{name} must lie in [{lower:g}, {upper:g}]{u}; got {_describe(bad)}{u}")


def check_positive(x, name: str, unit: str = "", *, strict: bool = True) -> None:
    """Raise ``ValueError`` if a concrete ``x`` is not (strictly) positive."""
    a = _concrete(x)
    if a is None:
        return
    bad = a[(a <= 0) if strict else (a < 0)]
    if bad.size:
        u = f" {unit}" if unit else ""
        what = "positive" if strict else "non-negative"
        raise ValueError(f"{name} must be {what}{u}; got {_describe(bad)}{u}")


def check_finite(x, name: str) -> None:
    """Raise ``ValueError`` if a concrete ``x`` contains NaN or infinity."""
    a = _concrete(x)
    if a is None:
        return
    n_bad = int(np.sum(~np.isfinite(a)))
    if n_bad:
        raise ValueError(f"{name} contains {n_bad} non-finite value(s) (NaN or inf)")


def require_x64(where: str) -> None:
    """Raise ``RuntimeError`` unless JAX's 64-bit mode is on.

    Fits need float64 (float32 loses the digits the Gauss–Newton steps and the
    Laplace covariance need). The library never flips the global flag
    itself; the message shows the one line a script adds.
    """
    # JAX's Config defines its flags as dynamic attributes
    if not jax.config.jax_enable_x64:  # pyright: ignore[reportAttributeAccessIssue]
        raise RuntimeError(
            f"{where} needs float64: add `jax.config.update('jax_enable_x64', True)` "
            "at the start of your script (the invphys command does this for you)"
        )
