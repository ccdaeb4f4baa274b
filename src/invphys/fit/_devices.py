"""Lanes split over the local devices of JAX's default backend (one computation).

A batched solve is ``vmap``-ped over independent lanes (pixels, problems). With more than one local device, :func:`over_devices` wraps
such a function in :func:`jax.shard_map` over a 1-D mesh of :func:`jax.local_devices`:
each device runs the function (its own ``lax.while_loop``, so a data-dependent early exit
on one device does not hold up the other) on its block of lanes, and the lane count is
padded by the caller to a multiple of :func:`n_devices`. With one device (one accelerator,
or a CPU exposed as one device) the function is returned unchanged: no sharding overhead.

On a CPU, JAX exposes one device unless told otherwise before it initialises its backend::

    import os
    os.environ["XLA_FLAGS"] = "--xla_force_host_platform_device_count=4"  # before JAX starts
    import jax  # or: jax.config.update("jax_num_cpu_devices", 4) before the first array

The ``invphys`` command does this itself (one device per usable core, ``--threads N`` or
``INVPHYS_THREADS`` to limit it); the library never changes it.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import jax
import numpy as np

__all__ = ["lane_mesh", "n_devices", "over_devices", "padded"]

_AXIS = "lanes"


@functools.lru_cache(maxsize=8)
def _mesh_of(devices: tuple) -> jax.sharding.Mesh | None:
    if len(devices) < 2:
        return None
    return jax.sharding.Mesh(np.array(devices, dtype=object), (_AXIS,))


def lane_mesh() -> jax.sharding.Mesh | None:
    """A 1-D mesh of the default backend's local devices; ``None`` for one device."""
    return _mesh_of(tuple(jax.local_devices()))


def n_devices() -> int:
    """How many local devices of the default backend the lanes are split over."""
    return len(jax.local_devices())


def padded(n: int, k: int | None = None) -> int:
    """``n`` rounded up to a multiple of ``k`` (default :func:`n_devices`), at least ``k``."""
    k = n_devices() if k is None else k
    return max(k, -(-int(n) // k) * k)


def over_devices(fn: Callable, batched: tuple[bool, ...], mesh) -> Callable:
    """``fn(*args)`` with the lanes (leading axis) of the arguments flagged in ``batched``
    split over ``mesh`` (the others replicated) and every output's leading axis joined.

    ``mesh=None`` returns ``fn``. The batched arguments' leading axes must be a multiple of
    the mesh size (:func:`padded`)."""
    if mesh is None:
        return fn
    lanes = jax.sharding.PartitionSpec(_AXIS)
    rep = jax.sharding.PartitionSpec()
    return jax.shard_map(
        fn,
        mesh=mesh,
        in_specs=tuple(lanes if b else rep for b in batched),
        out_specs=lanes,
        check_vma=False,
    )
