"""Conversion of sampling results to ArviZ ``InferenceData`` (the one place its API lives).

On Python 3.11 the resolver gives ArviZ 0.x, whose ``InferenceData`` this module builds;
ArviZ 1.x replaced it with ``xarray.DataTree``. Keeping the conversion behind
:func:`to_inference_data` means only this function changes when invphys moves on.
"""

from __future__ import annotations

import json

import numpy as np

from ._diagnostics import _arviz

__all__ = ["to_inference_data"]


def to_inference_data(result):
    """Convert a :class:`~invphys.fit.SampleResult` to an ``arviz.InferenceData``.

    Parameters
    ----------
    result
        The result of :func:`~invphys.fit.sample` or :func:`~invphys.fit.sample_nuts`.

    Returns
    -------
    ``arviz.InferenceData`` with a ``posterior`` group (one variable per free parameter,
    dims ``(chain, draw)``, in the parameter's unit; the kept steps after burn-in and
    thinning; for emcee every walker is one chain, walker ``e * walkers + w`` belonging to
    ensemble ``e``) and a ``sample_stats`` group (``lp``: log target density in the
    unconstrained space). The attributes hold the sampler, its settings, the verdict and
    the units. Write it with ``idata.to_netcdf(path)``; read it back with
    ``arviz.from_netcdf(path)``.

    Examples
    --------
    >>> import jax.numpy as jnp
    >>> from invphys.fit import Param
    >>> from invphys.fit._sample import sample
    >>> post = sample(lambda v: -0.5 * v["x"] ** 2, {"x": 0.1},
    ...               params={"x": Param(0.1)}, walkers=4, steps=200, progress=False)
    >>> idata = to_inference_data(post)
    >>> dict(idata.posterior.sizes)
    {'chain': 16, 'draw': 150}
    """
    az = _arviz()
    burn = int(result.settings.get("burn", 0))
    thin = int(result.settings.get("thin", 1))
    kept = np.asarray(result.chain)[burn::thin]
    posterior = {n: np.ascontiguousarray(kept[:, :, i].T) for i, n in enumerate(result.free)}
    lp = np.ascontiguousarray(np.asarray(result.log_prob)[burn::thin].T)
    units = {n: (result.params[n].unit or "") for n in result.free}
    attrs = {
        "created_by": "invphys.fit.to_inference_data",
        "sampler": result.sampler,
        "settings": json.dumps(result.settings, default=str),
        "units": json.dumps(units),
        "converged": int(bool(result.converged)),
        "verdict": result.verdict,
        "warnings": json.dumps(list(result.warnings)),
    }
    with np.errstate(all="ignore"):
        idata = az.from_dict(posterior=posterior, sample_stats={"lp": lp}, attrs=attrs)
    for n in result.free:
        if units[n]:
            idata["posterior"][n].attrs["units"] = units[n]  # groups are dynamic attributes
    return idata
