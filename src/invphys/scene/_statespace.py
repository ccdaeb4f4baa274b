r"""The state-space form of a one-surface scene (docs/physics.md §10.4).

The state after step k is x_k = (T_s,k, conduction state_k): the surface temperature the
step solved and the conduction component's state (the interior node's T_int, or the slab's
cell temperatures). The transition is the thermal model's own step,
x_k = f_k(x_{k−1}) (:meth:`~invphys.models.thermal.ThermalModel.simulate`'s loop body:
T_s,k solves the balance from the state before the step, then the state advances), plus
process noise; the observations are the scene's sensors applied to T_s,k, y_k = h_k(x_k).

Without a surface heat capacity T_s,k is algebraic (a function of the state before the
step and the step's drivers only): it has no memory, gets no process noise, and the
filter carries its uncertainty through the conduction state. With one, T_s,k carries the
storage term and gets the intensity ``process_noise_surface``.

Process-noise intensities (K s^-½), by state:

====================================  ====================================================
``process_noise_surface``             T_s, with ``surface_heat_capacity = true``
``process_noise_interior``            the node (``interior_node``, ``semi_infinite``)
``process_noise_top_cell``            the top cell of ``slab`` / ``soil_column``
``process_noise_deep_cells``          every deeper cell (one shared value; optional)
====================================  ====================================================
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from typing import NamedTuple

import jax
import jax.numpy as jnp
from jaxtyping import Array

from ..models.thermal import ThermalResult
from ._scene import Scene, _is_noise

#: Fixed Newton iterations of the surface-temperature solve inside the state-space
#: transition (from the previous step's T_s: within 4e-13 K of 12 iterations on the
#: SURFRAD drivers, BENCHMARKS.md); no early stop, so the step is smooth in the parameters.
STATE_SPACE_NEWTON_ITERATIONS = 6

__all__ = ["PROCESS_NOISE_NAMES", "ThermalStateSpace", "process_noise_names", "state_space"]

#: Every process-noise intensity name a state-space scene can have. [K s^-½]
PROCESS_NOISE_NAMES = (
    "process_noise_surface",
    "process_noise_interior",
    "process_noise_top_cell",
    "process_noise_deep_cells",
)
_NODES = ("interior_node", "semi_infinite")


class ThermalStateSpace(NamedTuple):
    """A scene in state-space form for one set of parameter values.

    Attributes
    ----------
    transition
        ``f(x, k) -> x``: the state after step k from the one before it. [K]
    observe
        ``h(x, k) -> y``: every sensor's noise-free reading at step k, in the scene's
        sensor order. [each sensor's unit]
    initial_mean
        The state before step 0 (the thermal model's initial carry; the conduction state
        from ``interior_temperature_initial``). [K]
    intensity
        Each state's process-noise intensity q (0 where none). [K s^-½]
    state_names
        ``"surface_temperature"`` then the conduction state's names (cells numbered).
    interior_index
        Index of the state reported as the interior temperature (the node, or the
        deepest cell).
    """

    transition: Callable[[Array, Array], Array]
    observe: Callable[[Array, Array], Array]
    initial_mean: Array
    intensity: Array
    state_names: tuple[str, ...]
    interior_index: int


def process_noise_names(scene: Scene) -> tuple[str, ...]:
    """The process-noise intensities a one-surface scene's state-space form has.

    Raises
    ------
    ValueError
        With several surfaces, or when the model has no state with memory (``r_value``
        without a surface heat capacity): the message names ``surface_heat_capacity =
        true``.
    """
    if not scene.single:
        raise ValueError("process_noise supports one surface; this scene has several")
    model = scene.surfaces[0].model
    cond = model.conduction_component
    names = ["process_noise_surface"] if model.surface_heat_capacity else []
    if cond.state_names == ("interior_temperature",):
        names.append("process_noise_interior")
    elif cond.state_names == ("cell_temperature",):
        names += ["process_noise_top_cell", "process_noise_deep_cells"]
    if not names:
        raise ValueError(
            f"process_noise needs a state with a heat capacity: conduction = "
            f"{model.conduction!r} has none; set [model] surface_heat_capacity = true (or "
            "choose interior_node, semi_infinite, slab or soil_column)"
        )
    return tuple(names)


def _intensities(scene: Scene, values: Mapping, n_cond: int) -> Array:
    model = scene.surfaces[0].model
    get = lambda name: jnp.asarray(values.get(name, 0.0), dtype=float)  # noqa: E731
    q_ts = get("process_noise_surface") if model.surface_heat_capacity else jnp.zeros(())
    names = model.conduction_component.state_names
    if names == ("interior_temperature",):
        q_cond = jnp.reshape(get("process_noise_interior"), (1,))
    elif names == ("cell_temperature",):
        deep = jnp.full((max(n_cond - 1, 0),), get("process_noise_deep_cells"))
        q_cond = jnp.concatenate([jnp.reshape(get("process_noise_top_cell"), (1,)), deep])
    else:
        q_cond = jnp.zeros((n_cond,))
    return jnp.concatenate([jnp.reshape(q_ts, (1,)), q_cond])


def state_space(scene: Scene, values: Mapping) -> ThermalStateSpace:
    """The state-space form of a one-surface ``scene`` at parameter ``values``.

    Parameters
    ----------
    scene
        A :class:`~invphys.scene.Scene` with one surface (any sensors but the rgb ones).
    values
        Parameter values (bare names), the process-noise intensities among them.

    Returns
    -------
    :class:`ThermalStateSpace`.

    Notes
    -----
    The sensors see a :class:`~invphys.models.thermal.ThermalResult` of one step whose
    ``surface_temperature`` is T_s,k; its other fields are NaN (every sensor today reads
    T_s and the drivers only; one that read a flux would give NaN, never a wrong number).
    """
    process_noise_names(scene)
    surf = scene.surfaces[0]
    phys = {k: x for k, x in values.items() if "." not in k and not _is_noise(k)}
    phys = {k: x for k, x in phys.items() if not k.startswith("process_noise_")}
    # The model's own step function and initial carry (the loop body of ``simulate``),
    # with a fixed count of Newton iterations: the filter differentiates the step (its
    # Jacobian, then the likelihood's gradient) and the nested Laplace takes central
    # differences of that gradient, so the step must be a smooth function of the
    # parameters. The early-stopping tail of the default solve changes its iteration
    # count between neighbouring parameter values; with it, q's 90 % interval covered
    # 0.805 (10-min steps) and 0.71 (5-min steps) of the correct-model replicates instead
    # of 0.88 and 0.89.
    model = dataclasses.replace(
        surf.model,
        newton_iterations=max(STATE_SPACE_NEWTON_ITERATIONS, surf.model.newton_iterations),
        newton_extra_iterations=0,
    )
    step, carry, inputs = model._prepare(phys, surf.drivers, surf.time_step)  # noqa: SLF001
    ts0, s0 = carry
    shape = jnp.shape(s0)
    n_cond = int(jnp.size(s0))
    drivers = surf.drivers
    v = scene.surface_values(values, surf.name)

    def transition(x, k):
        inp = jax.tree_util.tree_map(lambda a: a[k], inputs)
        (ts, s), _ = step((x[0], jnp.reshape(x[1:], shape)), inp)
        return jnp.concatenate([jnp.reshape(ts, (1,)), jnp.ravel(s)])

    nan = jnp.full((), jnp.nan)

    def observe(x, k):
        d = jax.tree_util.tree_map(lambda a: a[k], drivers)
        result = ThermalResult(x[0], nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, None)
        return jnp.stack([jnp.reshape(sen.predict(result, v, d), ()) for sen in scene.sensors])

    cond_names = surf.model.conduction_component.state_names
    if n_cond == 1:
        names = cond_names or ("state",)
    else:
        names = tuple(f"cell_{i}" for i in range(n_cond))
    return ThermalStateSpace(
        transition,
        observe,
        jnp.concatenate([jnp.reshape(jnp.asarray(ts0, float), (1,)), jnp.ravel(s0)]),
        _intensities(scene, values, n_cond),
        ("surface_temperature", *names),
        n_cond,
    )
