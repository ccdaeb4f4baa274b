"""End-to-end runs: a validated run → best fit → posterior → result folder.

This is the edge layer behind ``invphys fit`` and ``invphys demo``: it calls
:mod:`invphys.fit` (which never writes files) and writes the result folder
the result folder: ``series.csv``, ``figures/*.png``, ``chain.h5`` (as the sampler
runs), then ``result.json`` — written last and atomically, so its presence marks a
complete run — and ``report.md``/``report.html``.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import os
import re
import sys
from collections.abc import Callable, Mapping
from pathlib import Path
from time import perf_counter
from typing import Any

import numpy as np

from .fit import laplace_interval, posterior_predictive
from .report import json_default, result_dict, result_parameters
from .report._determined import apply_determined
from .report._result import sensor_kinds

__all__ = [
    "FitOutcome",
    "chain_binding",
    "check_chain",
    "check_enough_data",
    "check_output_folder",
    "code_fingerprint",
    "describe_run",
    "fit_run",
    "fit_run_colour_maps",
    "write_body_colour",
    "laplace_interval",
    "result_parameters",
    "simulate_run",
]


@dataclasses.dataclass(frozen=True)
class FitOutcome:
    """What :func:`fit_run` produced: the result dictionary and the objects behind it."""

    result: dict
    fit: Any
    posterior: Any | None
    folder: Path


def nuts_settings(mcmc, seed: int | None = None) -> dict:
    """Keyword arguments of :func:`invphys.fit.sample_nuts` for a run file's ``[mcmc]``.

    ``ensembles`` → ``chains``; ``burn`` (default ``steps // 4``) → ``num_warmup``, the
    window-adaptation steps (discarded); ``steps − burn`` → ``num_samples``, the kept draws
    per chain, so ``steps`` counts every iteration of a chain as it does for emcee;
    ``thin`` thins the draws; ``seed`` (or the ``seed`` argument) seeds the start and the
    PRNG key. ``walkers`` and ``moves`` are emcee's and are not used by NUTS.
    """
    burn = mcmc.steps // 4 if mcmc.burn is None else int(mcmc.burn)
    return {
        "chains": int(mcmc.ensembles),
        "num_warmup": burn,
        "num_samples": int(mcmc.steps) - burn,
        "thin": int(mcmc.thin),
        "seed": int(mcmc.seed if seed is None else seed),
    }


@functools.cache
def code_fingerprint() -> str:
    """SHA-256 of invphys's own source files (path and bytes, in path order).

    A chain file records it, so a chain drawn with other model code is not continued: the
    version string alone would not change between development commits.
    """
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for f in sorted(root.rglob("*.py")):
        h.update(f.relative_to(root).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def chain_binding(run) -> dict[str, Any]:
    """What a run's ``chain.h5`` belongs to: the settings, the input files and the code.

    ``run_sha256`` (the normalised settings, so comments and layout in the run file do not
    count), the SHA-256 of every log and video, and :func:`code_fingerprint`.
    """
    return {
        "run_sha256": run.run_sha256,
        "inputs": {i.role: i.sha256 for i in run.inputs if i.role != "run"},
        "code": code_fingerprint(),
    }


def _binding_change(stored: Mapping[str, Any] | None, now: Mapping[str, Any]) -> str:
    """What differs between a stored chain binding and this run's, in words."""
    if stored is None:
        return "it was written without a run binding (by the library, or an older invphys)"
    what = []
    if stored.get("run_sha256") != now["run_sha256"]:
        what.append("the run file's settings changed")
    old_in, new_in = stored.get("inputs", {}), now["inputs"]
    for role in sorted(set(old_in) | set(new_in)):
        if old_in.get(role) != new_in.get(role):
            kind, _, name = role.partition(":")
            label = {"log": "log", "video": "video"}.get(kind, kind)
            state = (
                "is new" if role not in old_in else "is gone" if role not in new_in else "changed"
            )
            what.append(f"the {label} {name!r} {state}")
    if stored.get("code") != now["code"]:
        what.append("the invphys code changed")
    return ", ".join(what) or "its binding differs"


_EARLY_SETTINGS = ("walkers", "ensembles", "seed", "stretch")


def check_chain(run, out: str | Path, *, mcmc: bool | None = None, seed=None, restart=False):
    """Check ``out/chain.h5`` against the run before anything is fitted or written.

    Returns the chain file's path when an emcee posterior will be drawn (else ``None``).
    Raises :class:`invphys.fit.ChainFileError` (exit status 2 on the command line) when the
    file is damaged or foreign, belongs to another run — other settings, inputs or code —
    or was drawn with other sampler settings; ``restart=True`` skips the check (the old
    file is replaced when sampling starts).
    """
    from .fit import ChainFileError
    from .io._chain import ChainFile

    do_mcmc = run.mcmc.enabled if mcmc is None else mcmc
    if not do_mcmc or run.mcmc.sampler == "nuts":
        return None
    path = Path(out) / "chain.h5"
    if restart or not path.exists():
        return path
    if path.is_dir():
        raise ChainFileError(f"{path} is a folder, not a chain file; move it or use another --out")
    stored = ChainFile(path).stored()
    assert stored is not None  # the file exists
    binding, settings = stored
    now = chain_binding(run)
    if binding is not None:
        binding = {k: v for k, v in binding.items() if k != "scales"}  # the start, not a key
    if binding != now:
        raise ChainFileError(
            f"{path} belongs to another run ({_binding_change(binding, now)}); use --restart "
            "to start a new chain, or another --out"
        )
    s = run.mcmc
    want = {"walkers": s.walkers, "ensembles": s.ensembles, "stretch": 2.0}
    want["seed"] = s.seed if seed is None else seed
    diffs = [
        f"{k}: file has {settings.get(k)!r}, this run {want[k]!r}"
        for k in _EARLY_SETTINGS
        if k in settings and settings.get(k) != want[k]
    ]
    if settings.get("moves", "stretch") != s.moves:
        diffs.append(f"moves: file has {settings.get('moves', 'stretch')!r}, this run {s.moves!r}")
    if diffs:
        raise ChainFileError(
            f"{path} was drawn with other [mcmc] settings ({'; '.join(diffs)}); use --restart "
            "to start a new chain, or another --out"
        )
    return path


_NAME_MAX, _PATH_MAX = 255, 4096  # bytes, as on Linux, macOS and most file systems


def check_output_folder(out: str | Path, run=None) -> Path:
    """Check that ``out`` can be the result folder, before anything is computed or written.

    Refused (:class:`invphys.internal._errors.InputError`, exit status 2), each with the fix:
    an existing file; a path under a file; a path one of the run's input files would fall
    under or that is one of them; a name too long for the file system; a folder that cannot
    be created or written (no permission). Returns the path, not created.
    """
    from .internal._errors import InputError

    out = Path(out)
    shown = str(out)
    raw = os.fsencode(out)
    long_part = next((p for p in out.parts if len(os.fsencode(p)) > _NAME_MAX), None)
    if long_part is not None or len(raw) > _PATH_MAX:
        what = (
            f"a name of {len(os.fsencode(long_part))} bytes (the file system allows {_NAME_MAX})"
            if long_part is not None
            else f"{len(raw)} bytes (the file system allows {_PATH_MAX})"
        )
        raise InputError(
            f"output folder {shown[:80]}{'…' if len(shown) > 80 else ''}: the path has {what}; "
            "choose a shorter --out"
        )
    if run is not None:
        for i in run.inputs:
            src = Path(i.path).resolve()
            if src == out.resolve():
                raise InputError(
                    f"output folder {shown} is the {i.role.replace(':', ' ')} input file; "
                    "give a folder for the results with --out"
                )
    if out.exists() and not out.is_dir():
        raise InputError(f"output folder {shown} is a file; give a folder with --out")
    parent = out
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise InputError(
            f"output folder {shown}: {parent} is a file, so no folder can be made under it; "
            "give another --out"
        )
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(
            f"output folder {shown}: {parent} is not writable (permission denied); give "
            "another --out"
        )
    return out


def check_enough_data(run, problem) -> None:
    """Refuse a fit with no more usable observations than free parameters (exit status 2).

    The free parameters count the noise model's too (σ and, for AR(1), ρ per sensor).
    """
    from .internal._errors import InputError

    free = [n for n, p in problem.params.items() if not p.fixed]
    if not free:
        raise InputError(
            "nothing to fit: every parameter is fixed; free one in [surfaces.parameters] "
            "(e.g. [surfaces.parameters.albedo]) or use `invphys simulate`",
            file=run.path,
        )
    n = problem.n_data
    if n > len(free):
        return
    a, b = run.time[0], run.time[-1]
    per = ", ".join(f"{o.name}: {o.n_valid}" for o in problem.observations)
    raise InputError(
        f"only {n} usable observation(s) ({per}) from {a} to {b} for {len(free)} free "
        f"parameters ({', '.join(free)}): a fit needs more observations than parameters; "
        "use a longer window, fix parameters, or see run.warnings for the gaps and masked "
        "steps",
        file=run.path,
    )


def _stage(progress: bool, message: str) -> None:
    """One line on stderr for a long stage without a progress bar (``progress=True``)."""
    if progress:
        print(f"invphys: {message}", file=sys.stderr, flush=True)


def fit_run(
    run,
    out: str | Path,
    *,
    mcmc: bool | None = None,
    seed: int | None = None,
    progress: bool = True,
    extra: Mapping[str, Any] | Callable[[dict, Any], Mapping[str, Any]] | None = None,
    title: str | None = None,
    fusion: bool | None = None,
    restart: bool = False,
    variants: Mapping[str, Mapping[str, float]] | None = None,
) -> FitOutcome:
    """Fit a validated run and write its result folder.

    Parameters
    ----------
    run
        A :class:`invphys.build.Run` (from :func:`invphys.load_run`).
    out
        Result folder (created).
    mcmc
        Sample the posterior (default: the run file's ``[mcmc] enabled``).
    seed
        Sampler seed (default: the run file's).
    progress
        Show progress bars.
    extra
        Extra top-level keys for ``result.json`` (e.g. ``validation``, ``variants``), or a
        function ``extra(result, best_fit)`` returning them, called with the finished
        ``result.json`` content and the :class:`~invphys.fit.ProblemFit` just before the
        files are written (the demo adds its validation this way; ``result.json`` is
        written once).
    title
        Report title.
    fusion
        Compare each sensor alone with all together
        (:func:`invphys.fit.sensor_contributions`; the report's "Posterior width by
        sensor" table and what the fusion resolved; one more least-squares fit per sensor).
        Default: the run file's ``[fit] sensor_contributions``, whose default is on for two
        or three sensors and off for more.
    restart
        Replace ``out/chain.h5`` with a new chain instead of continuing it. Without it, an
        existing chain file that belongs to another run (other settings, input files or
        invphys code) or other ``[mcmc]`` settings raises
        :class:`~invphys.fit.ChainFileError` before anything is fitted or written
        (:func:`check_chain`).
    variants
        Model-structure variants fitted to the same data: label → ``{parameter: best
        fit}``. A parameter they move by more than its interval's width is not determined
        (``reason`` in ``result.json``; docs/verdicts.md). ``None`` (default): the run
        file's ``[variants]`` table, fitted here by least squares (one best fit each; in
        ``result.json`` as ``model_variants``).

    Returns
    -------
    :class:`FitOutcome`.

    Notes
    -----
    The steps, in order: build the problem; the best fit with the run's ``[fit]`` options
    (:func:`invphys.fit.fit_problem`); the posterior with the ``[mcmc]`` sampler; the series,
    figures and energy budget at the posterior median (or the best fit); the ``result.json``
    content; the fusion comparison; then ``series.csv``, ``result.json`` (last, atomically)
    and the report.
    """
    from .build import build_problem

    check_output_folder(out, run)
    if run.model.process_noise:
        return _fit_state_space_run(
            run,
            out,
            mcmc=mcmc,
            seed=seed,
            restart=restart,
            progress=progress,
            title=title,
            extra=extra,
            variants=variants,
        )
    chain = check_chain(run, out, mcmc=mcmc, seed=seed, restart=restart)
    problem = build_problem(run)
    check_enough_data(run, problem)
    out = _result_folder(out)
    use_priors = problem.has_informative_priors
    ls_kw = run.fit.least_squares_options()
    pf = _best_fit(problem, use_priors, ls_kw, progress)
    problem = pf.problem
    do_mcmc = run.mcmc.enabled if mcmc is None else mcmc
    post = _posterior(run, problem, pf, chain, seed, progress, restart) if do_mcmc else None
    centre = post.values if post is not None else _best_values(pf)
    series, figures, rmse, energy_warnings = _series(run, problem, post, centre, out)
    figures += _posterior_figures(post, out)
    result = result_dict(run, problem, pf, post, rmse, figures, energy_warnings, title)
    result["model_adequacy"] = _adequacy(run, pf, progress)
    labels = _variant_labels(run, problem, result["model_adequacy"]) if variants is None else ()
    if labels:
        declared = _fit_variants(run, labels, use_priors, ls_kw, progress)
        result["model_variants"] = declared
        variants = {label: v["values"] for label, v in declared.items()}
        if run.variants is not None and run.variants.stacking and run.variants.labels:
            _add_stacking(result, run, pf, declared, {"use_priors": use_priors, **ls_kw}, progress)
    apply_determined(result, problem.params, pf.result, post, variants, sensor_kinds(run))
    if _wants_fusion(run, fusion):
        _add_fusion(result, run, problem, pf, post, use_priors, ls_kw, progress)
    if post is not None and not post.converged:
        result["warnings"].append("the posterior sample did not converge: " + post.verdict)
    if callable(extra):
        extra = extra(result, pf)
    if extra:
        result.update(extra)
    _write_series(out, series)
    if post is not None:
        _write_posterior(out, run, problem, post, result)
    else:
        (out / "posterior.nc").unlink(missing_ok=True)  # an earlier run's, now stale
    return _write_result(out, result, pf, post)


def _fit_state_space_run(
    run,
    out,
    *,
    mcmc: bool | None,
    seed: int | None,
    restart: bool,
    progress: bool,
    title: str | None,
    extra: Mapping[str, Any] | Callable[[dict, Any], Mapping[str, Any]] | None,
    variants: Mapping[str, Mapping[str, float]] | None,
) -> FitOutcome:
    """``fit_run`` with ``[model] process_noise = true``: the grey-box state-space fit.

    The best fit and the joint Laplace (:func:`invphys.fit.fit_state_space`), the filtered
    and smoothed interior temperature and the standardised innovations (``series.csv``, a
    figure, ``result.json``'s ``innovations``), then — when the run samples — the emcee
    posterior of the filter's log-likelihood plus the log prior (:func:`invphys.fit.sample`,
    checkpointed to ``chain.h5`` like the ordinary path, ``posterior.nc`` written, the
    posterior median and 5–95 % quantiles reported beside the Laplace ones), then the
    report. The series are the filter's at the best fit (the MAP), not at the posterior
    median.
    """
    import pandas as pd

    from . import __version__
    from .build import build_state_space_problem
    from .fit import fit_state_space, state_space_series
    from .report import _statespace as ss_report

    do_mcmc = run.mcmc.enabled if mcmc is None else mcmc
    if do_mcmc and run.mcmc.sampler == "nuts":
        from .internal._errors import RunFileError

        raise RunFileError(
            "NUTS is not validated against emcee for the state-space likelihood: on the "
            "demo day its posterior has ridges far narrower than its marginal widths (and a "
            "funnel in the measurement σ), where NUTS from the best fit diverges at every "
            "step with a diagonal mass matrix and needs tens of leapfrog steps per draw "
            "with a dense one (docs/validation.md); use emcee",
            key="[mcmc] sampler",
            expected='"emcee" with [model] process_noise = true',
            found='"nuts"',
        )
    chain = check_chain(run, out, mcmc=do_mcmc, seed=seed, restart=restart)
    problem = build_state_space_problem(run)
    check_enough_data(run, problem)
    out = _result_folder(out)
    _stage(progress, "fitting the state-space model (Kalman-filter likelihood)")
    t0 = perf_counter()
    fit = fit_state_space(problem, max_steps=run.fit.max_steps)
    _stage(
        progress,
        f"state space: {'converged' if fit.converged else 'DID NOT CONVERGE'} in "
        f"{perf_counter() - t0:.1f} s",
    )
    series = state_space_series(problem, fit.values, fit)
    diag = series.pop("innovation_diagnostics")
    idx = np.concatenate([np.arange(a, b) for a, b in run.segments])
    time = run.time[idx]
    cols = dict(series)
    for j, o in enumerate(problem.observations):
        cols[f"{o.name}_observed"] = np.where(problem.mask[:, j], problem.y[:, j], np.nan)
    ss_report.plot_interior_temperature(
        time,
        series["interior_filtered"],
        series["interior_filtered_sd"],
        series["interior_smoothed"],
        series["interior_smoothed_sd"],
        out / "figures" / "interior_temperature.png",
    )
    figures = [
        _figure(
            "figures/interior_temperature.png",
            "interior temperature: filtered (from the data up to each step) and smoothed "
            "(all data), 90 % bands",
        )
    ]
    post = None
    if do_mcmc:
        assert chain is not None  # check_chain gives emcee's chain file when sampling
        post = _state_space_posterior(run, problem, fit, chain, seed, progress, restart)
        figures += _posterior_figures(post, out)
    warnings = [] if fit.converged else ["the best fit did not converge"]
    result = ss_report.state_space_result(
        problem, fit, diag, figures, warnings, title=title, version=__version__
    )
    result["fit"]["n_free"] = len(fit.free)
    result["fit"]["rmse"] = {
        o.name: float(
            np.sqrt(np.nanmean((cols[f"{o.name}_observed"] - cols[f"{o.name}_predicted"]) ** 2))
        )
        for o in problem.observations
    }
    result["fit"]["rmse_unit"] = {o.name: o.unit for o in problem.observations}
    result["model_adequacy"] = ss_report.innovation_adequacy(diag)
    if post is not None:
        ss_report.add_posterior(result, problem.params, fit, post, variants)
    result = ss_report.complete_result(result, run, problem, fit, post)
    more = extra(result, fit) if callable(extra) else extra
    if more:
        result.update(more)
    _write_series(out, pd.DataFrame(cols, index=pd.DatetimeIndex(time, name="time")))
    if post is not None:
        _write_posterior(out, run, problem, post, result, time=time)
    else:
        (out / "posterior.nc").unlink(missing_ok=True)  # an earlier run's, now stale
    return _write_result(out, result, fit, post)


def _inside_bounds(params, values: Mapping[str, float], free) -> dict[str, float]:
    """``values`` with any free parameter within 2 % of a finite bound's range moved there
    (the walkers' start: at a bound the unconstrained coordinate is far out in a tail)."""
    out = dict(values)
    for n in free:
        p = params[n]
        if p.lower is None or p.upper is None:
            continue
        lo, hi = float(p.lower), float(p.upper)
        edge = 0.02 * (hi - lo)
        out[n] = float(min(max(out[n], lo + edge), hi - edge))
    return out


def _state_space_posterior(run, problem, fit, chain: Path, seed, progress: bool, restart: bool):
    """emcee on the state-space log-posterior, checkpointed to ``chain`` (bound to the run).

    The walkers start in a ball of 0.1 × the joint Laplace covariance around the best fit
    (a small relative ball for the parameters without a Laplace σ), with parameters at a
    bound moved 2 % of their range inside.
    """
    from .fit._sample import sample
    from .io._chain import ChainFile
    from .report._progress import progress_bar

    s = run.mcmc
    if restart and chain.exists():
        chain.unlink()
    start = dataclasses.replace(fit, values=_inside_bounds(problem.params, fit.values, fit.free))
    _stage(
        progress,
        f"state space: emcee, {s.ensembles} × {s.walkers} walkers × {s.steps} steps on the "
        "filter's log-likelihood",
    )
    with progress_bar("invphys.fit.sample", disable=not progress) as bar:
        return sample(
            problem,
            start,
            walkers=s.walkers,
            steps=s.steps,
            ensembles=s.ensembles,
            burn=s.burn,
            thin=s.thin,
            seed=s.seed if seed is None else seed,
            backend=ChainFile(chain, chain_binding(run)),
            progress=bar,
            moves=s.moves,
        )


_TEMPORARY = re.compile(r"^\..+\.[A-Za-z0-9_]{8}\.tmp$")  # io._atomic's mkstemp names


def _result_folder(out: str | Path) -> Path:
    """The result folder and its ``figures/``, created; temporaries a killed run left, removed.

    An atomic write removes its temporary file on any exception, but not after ``kill -9``:
    those (``.result.json.1a2b3c4d.tmp``) are deleted here, on the next run.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "figures").mkdir(exist_ok=True)
    for folder in (out, out / "figures"):
        for p in folder.glob(".*.tmp"):
            if _TEMPORARY.match(p.name) and p.is_file():
                p.unlink(missing_ok=True)
    return out


def describe_run(run, out: str | Path | None = None, *, mcmc: bool | None = None) -> str:
    """What ``invphys fit`` would use, after every load-time check, without fitting.

    Runs :func:`check_output_folder`, :func:`check_chain`, builds the problem and
    :func:`check_enough_data` (each raises on bad input), then lists the window, the model
    steps and segments, the free parameters, the sensors with their usable observations,
    the sampler and the warnings. ``invphys check RUN.toml`` prints it.
    """
    from .build import build_problem
    from .report._summary import _warning_lines

    out = Path(out if out is not None else run.output.dir)
    check_output_folder(out, run)
    dt = run.model.time_step_seconds
    lines = [
        f"run file: {run.path}",
        f"window: {run.time[0]} to {run.time[-1]} ({run.n_steps} steps of {dt / 60:g} min)",
        f"segments: {len(run.segments)} (longest {run.longest_segment[1] - run.longest_segment[0]}"
        " steps, the one fitted)",
    ]
    if run.colour_videos:
        lines += _describe_colour(run)
    if run.videos or run.colour_videos:
        lines += _describe_video(run) if run.videos else []
        if not run.sensors and not run.rgb_sensors:  # `invphys fit-pixels` is its command
            lines += _warning_lines(list(run.warnings))
            lines.append(f"maps would go to {out / 'maps.nc'}")
            return "\n".join(lines)
    chain = check_chain(run, out, mcmc=mcmc)
    if run.model.process_noise:  # the state-space problem's own checks (docs/physics.md)
        from .build import build_state_space_problem

        problem = build_state_space_problem(run)
        lines[-1] = f"segments: {len(run.segments)} (every one fitted, the filter across gaps)"
        lines.append(
            f"likelihood: state space, the {run.model.state_filter.upper()} approximation "
            "(process noise; white sensor noise)"
        )
    else:
        problem = build_problem(run)
    check_enough_data(run, problem)
    lines += [
        "free parameters: "
        + ", ".join(
            f"{n} [{p.unit}]" if p.unit else n for n, p in problem.params.items() if not p.fixed
        ),
        "sensors: "
        + ", ".join(
            f"{o.name} ({o.n_valid} usable, noise {o.noise})" for o in problem.observations
        ),
    ]
    do_mcmc = run.mcmc.enabled if mcmc is None else mcmc
    if not do_mcmc:
        lines.append("posterior: not sampled ([mcmc] enabled = false or --no-mcmc)")
    else:
        s = run.mcmc
        what = f"{s.sampler}, {s.ensembles} × {s.walkers} walkers, {s.steps} steps"
        if s.sampler == "nuts":
            what = f"nuts, {s.ensembles} chains, {s.steps} steps"
        state = "continued" if chain is not None and chain.exists() else "new"
        lines.append(f"posterior: {what}" + (f"; chain.h5: {state}" if chain else ""))
    lines += _warning_lines(list(run.warnings))
    lines.append(f"results would go to {out}")
    return "\n".join(lines)


def _describe_colour(run) -> list[str]:
    """``invphys check``'s lines on a run's colour stack (read, geometry and irradiance built)."""
    from .build import colour_run_inputs

    inp = colour_run_inputs(run)
    n, ny, nx, _ = inp["observation"].shape
    cs = inp["sensor"]
    n_sat = int(np.asarray(inp["saturated"]).any(axis=0).sum())
    regions = "no labels" if inp["labels"] is None else (
        f"{len(np.unique(inp['labels'][inp['labels'] > 0]))} labelled regions"
    )  # fmt: skip
    return [
        f"colour stack: {cs.path} ({n} frames of {ny} × {nx} pixels in the window, "
        f"{cs.encoding}); {n_sat} pixels with saturated frames; {regions}",
        f"colour model: {cs.brdf}; free parameters per pixel: "
        + ", ".join(k for k, p in inp["params"].items() if not p.fixed),
    ]


def _describe_video(run) -> list[str]:
    """``invphys check``'s lines on a run's video sensor (after the video's load-time checks)."""
    from .build import run_pixel_inputs

    inp = run_pixel_inputs(run)
    n, ny, nx = inp["observation"].shape
    c = inp["counts"]
    bad = ", ".join(
        f"{c[k]} {words}"
        for k, words in (("dead", "dead"), ("no_data", "without data"), ("too_few", "too short"))
        if c[k]
    )
    free = [f"{k} [{p.unit}]" if p.unit else k for k, p in inp["params"].items() if not p.fixed]
    lines = [
        f"video: {inp['video_sensor'].path} ({n} frames of {ny} × {nx} pixels in the window); "
        f"{c['usable']} of {c['selected']} selected pixels can be fitted"
        + (f" ({bad})" if bad else ""),
        "free parameters per pixel: " + ", ".join(free),
    ]
    if c["out_of_range"]:
        lines.append(
            f"warning: {c['out_of_range']} video value(s) outside the physical range of "
            f"{inp['video_sensor'].quantity.replace('_', ' ')} are left out as missing"
        )
    return lines


def _best_fit(problem, use_priors: bool, ls_kw: Mapping[str, Any], progress: bool):
    """The two-step feasible GLS best fit, with a line on stderr before and after."""
    from .fit._problem import fit_problem

    n_free = sum(1 for p in problem.physical_params.values() if not p.fixed)
    _stage(
        progress,
        f"least squares: {n_free} free physical parameters (and the noise model's), "
        f"{problem.n_data} observations "
        f"({', '.join(o.name for o in problem.observations)}), at most "
        f"{ls_kw['max_steps']} steps (compiling the model first)...",
    )
    t_ls = perf_counter()
    pf = fit_problem(problem, use_priors=use_priors, **ls_kw)
    _stage(
        progress,
        f"least squares: {'converged' if pf.result.converged else 'DID NOT CONVERGE'} in "
        f"{perf_counter() - t_ls:.1f} s",
    )
    return pf


def _best_values(pf) -> dict[str, float]:
    """Every parameter's best-fit value, the noise estimates included."""
    return {**{k: float(v) for k, v in pf.result.values.items()}, **pf.values}


def _posterior(run, problem, pf, chain: Path | None, seed: int | None, progress: bool, restart):
    """The posterior with the run's ``[mcmc]`` sampler: emcee (checkpointed) or NUTS.

    emcee's chain goes to ``chain`` (checked by :func:`check_chain`), bound to the run. A
    resumed chain keeps the noise scales it was started with (they set the σ priors), so
    resuming does not need the least-squares fit to repeat bit for bit.
    """
    s = run.mcmc
    if s.sampler == "nuts" or chain is None:
        from .fit._nuts import sample_nuts

        return sample_nuts(problem, pf.values, **nuts_settings(s, seed))  # no chain.h5
    from .fit._sample import sample
    from .io._chain import ChainFile
    from .report._progress import progress_bar

    if restart and chain.exists():
        chain.unlink()
    stored = ChainFile(chain).stored()
    scales = (stored[0] or {}).get("scales") if stored is not None else None
    if scales is not None and scales != json.loads(json.dumps(problem.scales)):
        problem = problem.with_scales(scales)
    binding = {**chain_binding(run), "scales": dict(problem.scales)}
    with progress_bar("invphys.fit.sample", disable=not progress) as bar:
        return sample(
            problem,
            pf.values,
            walkers=s.walkers,
            steps=s.steps,
            ensembles=s.ensembles,
            burn=s.burn,
            thin=s.thin,
            seed=s.seed if seed is None else seed,
            backend=ChainFile(chain, binding),
            progress=bar,
            moves=s.moves,
        )


def _figure(path: str, caption: str) -> dict[str, str]:
    return {"path": path, "caption": caption}


def _series(run, problem, post, centre, out: Path):
    """Observed, model, residual (and band) per sensor, and the energy budget per surface.

    Returns the columns, the figures drawn, each sensor's RMSE and the energy warnings.
    """
    import jax
    import jax.numpy as jnp
    import pandas as pd

    from .report import _figures as figs

    pred = jax.jit(lambda v: problem.predict(v))({k: jnp.asarray(v) for k, v in centre.items()})
    bands = posterior_predictive(problem, post, 200, 1) if post is not None else {}
    a, b = run.longest_segment
    time = run.time[a:b]
    cols: dict[str, np.ndarray] = {}
    figures = []
    rmse = {}
    for o in problem.observations:
        y = np.where(o.mask, o.values, np.nan)
        p = np.asarray(pred[o.name])
        cols[f"{o.name}_observed"] = y
        cols[f"{o.name}_model"] = p
        cols[f"{o.name}_residual"] = y - p
        rmse[o.name] = float(np.sqrt(np.nanmean((y - p) ** 2)))
        if o.name in bands:
            cols[f"{o.name}_p05"], cols[f"{o.name}_p95"] = bands[o.name]
        figs.plot_fit(
            time,
            y,
            p,
            out / "figures" / f"fit_{o.name}.png",
            band=bands.get(o.name),
            ylabel=o.unit,
            title=f"{o.name}: data and model",
        )
        figures.append(
            _figure(
                f"figures/fit_{o.name}.png",
                f"{o.name}: observed (dots), model (line)"
                + (", 90 % posterior-predictive band" if o.name in bands else ""),
            )
        )
        figs.plot_residuals(time, y - p, out / "figures" / f"residuals_{o.name}.png", ylabel=o.unit)
        figures.append(_figure(f"figures/residuals_{o.name}.png", f"{o.name}: residuals over time"))
    energy_warnings = _energy_budget(run, problem, centre, time, cols, figures, out)
    series = pd.DataFrame(cols, index=pd.DatetimeIndex(time, name="time"))
    return series, figures, rmse, energy_warnings


def _energy_budget(run, problem, centre, time, cols, figures, out: Path) -> list[str]:
    """Each surface's energy budget at ``centre`` into ``cols`` and a figure; warnings where
    the surface-temperature solve left a residual above 1e-6 W m⁻²."""
    import jax
    import jax.numpy as jnp

    from .report import _figures as figs

    warnings: list[str] = []
    scene_sim = problem.scene
    if scene_sim is None:
        return warnings
    sims = jax.jit(lambda v: scene_sim.simulate(v))({k: jnp.asarray(v) for k, v in centre.items()})
    for sname, r in sims.items():
        flux = {
            "shortwave_absorbed": np.asarray(r.shortwave_absorbed),
            "longwave_absorbed": np.asarray(r.longwave_absorbed),
            "longwave_emitted": -np.asarray(r.longwave_emitted),
            "convection": -np.asarray(r.convection),
            "conduction": -np.asarray(r.conduction),
        }
        if run.model.latent_heat:
            flux["latent_heat"] = -np.asarray(r.latent_heat)
        if run.model.surface_heat_capacity:
            flux["storage"] = -np.asarray(r.storage)
        for k, v in flux.items():
            cols[f"{sname}_{k}"] = v
        cols[f"{sname}_surface_temperature"] = np.asarray(r.surface_temperature)
        cols[f"{sname}_interior_temperature"] = _deepest(r.interior_temperature)
        cols[f"{sname}_energy_residual"] = np.asarray(r.residual)
        worst = float(np.max(np.abs(np.asarray(r.residual))))
        if not worst <= 1e-6:
            warnings.append(
                f"{sname}: energy-balance residual up to {worst:.3g} W m-2 after the "
                "surface-temperature solve (expected <= 1e-6): the solve did not converge "
                "at some steps"
            )
        figs.plot_energy_budget(time, flux, out / "figures" / f"energy_budget_{sname}.png")
        figures.append(
            _figure(
                f"figures/energy_budget_{sname}.png",
                f"{sname}: energy budget (toward the surface positive)",
            )
        )
    return warnings


def _deepest(a) -> np.ndarray:
    """A series for one CSV column: a slab's ``(time, cells)`` profile gives its deepest cell
    (the interior temperature; the surface cell is column 0)."""
    a = np.asarray(a)
    return a[:, -1] if a.ndim == 2 else a


def _posterior_figures(post, out: Path) -> list[dict[str, str]]:
    """The corner and trace plots of a posterior sample (none without one)."""
    if post is None:
        return []
    from .report import _figures as figs

    figs.plot_corner(post.samples, out / "figures" / "corner.png")
    figs.plot_chains(post.chain, list(post.free), out / "figures" / "chains.png")
    return [
        _figure("figures/corner.png", "posterior: pairwise marginals with 5/50/95 % quantiles"),
        _figure("figures/chains.png", "chains (trace plots)"),
    ]


def _n_instruments(run) -> int:
    return len(run.sensors) + len(run.rgb_sensors)


#: Above this many sensors a run compares each alone with all only when asked.
FUSION_DEFAULT_MAX = 3


def _wants_fusion(run, fusion: bool | None) -> bool:
    """Compare each sensor alone with all together: ``fusion``, else the run file's
    ``[fit] sensor_contributions``, else on for 2–:data:`FUSION_DEFAULT_MAX` sensors."""
    n = _n_instruments(run)
    if fusion is None:
        fusion = getattr(run.fit, "sensor_contributions", None)
    if fusion is None:
        fusion = n <= FUSION_DEFAULT_MAX
    return bool(fusion) and n >= 2


def _adequacy(run, pf, progress: bool) -> dict:
    """The ``model_adequacy`` block: the residual tests and the offset variant."""
    from .fit._adequacy import model_adequacy
    from .report._adequacy import adequacy_dict, offset_accuracy

    sd = offset_accuracy(run.sensors)
    _stage(progress, "adequacy: residual tests" + (" and the offset variant..." if sd else "..."))
    t0 = perf_counter()
    adq = model_adequacy(pf, run.model.time_step_seconds, offset_sd=sd)
    _stage(
        progress,
        f"adequacy: {'adequate' if adq.adequate else 'NOT adequate'} "
        f"in {perf_counter() - t0:.1f} s",
    )
    return adequacy_dict(
        adq,
        kinds={s.name: s.kind for s in run.sensors},
        units={o.name: o.unit for o in pf.problem.observations},
        conduction=run.model.conduction,
    )


def _variant_problem(run, field: str, choice: str):
    """The problem of the run with one ``[variants]`` choice applied."""
    from .build import build_problem

    if field == "convection":
        run = dataclasses.replace(run, model=dataclasses.replace(run.model, convection=choice))
    prob = build_problem(run)
    if field == "noise":
        noisy = [dataclasses.replace(o, noise=choice) for o in prob.observations]
        prob = type(prob)(prob.predict, prob.physical_params, noisy, scene=prob.scene)
    return prob


def _variant_labels(run, problem, adequacy: Mapping[str, Any]) -> tuple:
    """The ``(label, field, choice)`` structures to refit: the ``[variants]`` table's, or,
    when it declares none and the model fails the adequacy tests, the automatic two (the
    other noise model and the other convection; ``[variants] automatic``)."""
    from .report._adequacy import NOT_ADEQUATE

    spec = run.variants
    if spec is not None and spec.labels:
        return spec.labels
    if (spec is not None and not spec.automatic) or adequacy.get("verdict") != NOT_ADEQUATE:
        return ()
    ar1 = any(o.noise != "white" for o in problem.observations)
    noise = "white" if ar1 else "ar1"
    convection = "flat_plate" if run.model.convection == "simple" else "simple"
    return (
        (f'noise = "{noise}" (automatic)', "noise", noise),
        (f'convection = "{convection}" (automatic)', "convection", convection),
    )


def _fit_variants(
    run, labels: tuple, use_priors: bool, ls_kw: Mapping[str, Any], progress: bool
) -> dict:
    """Each structure of ``labels`` fitted by least squares as the run is: label →
    ``{"field", "choice", "converged", "values"}`` (the physical parameters' best fits)."""
    from .fit._problem import fit_problem

    out = {}
    for label, field, choice in labels:
        _stage(progress, f"variants: fitting {label}...")
        t0 = perf_counter()
        prob = _variant_problem(run, field, choice)
        white = all(o.noise == "white" for o in prob.observations)
        vf = fit_problem(prob, rounds=0 if white else 1, use_priors=use_priors, **ls_kw)
        free = [k for k in vf.result.free if k in prob.physical_params]
        out[label] = {
            "field": field,
            "choice": choice,
            "converged": bool(vf.result.converged),
            "values": {
                k: float(v) for k, v in vf.result.values.items() if k in prob.physical_params
            },
            "stderr": {k: float(vf.result.stderr[k]) for k in free},
        }
        _stage(progress, f"variants: {label} in {perf_counter() - t0:.1f} s")
    return out


def _add_stacking(result, run, pf, declared: Mapping, fit_kw: Mapping, progress: bool) -> None:
    """Stacking weights of this fit and the declared variants (blocked cross-validation),
    and each shared parameter's model-averaged interval (``parameters.<name>.averaged``)."""
    from .build import build_problem
    from .fit._adequacy import correlation_time
    from .fit._stacking import mixture_interval, stack

    dt = run.model.time_step_seconds
    tau = max([correlation_time(float(r), dt) for r in pf.rho.values()] or [0.0])
    problems = {"this fit": build_problem(run)}
    for label, v in declared.items():
        problems[label] = _variant_problem(run, v["field"], v["choice"])
    _stage(progress, f"stacking: {len(problems)} structures, blocked cross-validation...")
    t0 = perf_counter()
    starts = {"this fit": pf.result.values, **{k: v["values"] for k, v in declared.items()}}
    st = stack(problems, dt, tau, fit_kw, starts=starts)
    if st is None:
        result["warnings"].append(
            "stacking: the series is too short for two held-out blocks of 3 correlation "
            f"times ({tau / 3600:.1f} h) and 2 h; no model weights"
        )
        return
    _stage(progress, f"stacking: {len(st.block_hours)} blocks in {perf_counter() - t0:.1f} s")
    result["stacking"] = {
        "weights": {k: float(w) for k, w in zip(st.labels, st.weights, strict=True)},
        "weights_ci90": {
            k: [float(a), float(b)] for k, (a, b) in zip(st.labels, st.weights_ci90, strict=True)
        },
        "block_hours": list(st.block_hours),
        "correlation_time_s": float(tau),
    }
    fits = [
        (pf.result.values, pf.result.stderr),
        *((v["values"], v["stderr"]) for v in declared.values()),
    ]
    for name, entry in result["parameters"].items():
        if entry.get("fixed") or not all(name in se for _, se in fits):
            continue
        means = [float(vals[name]) for vals, _ in fits]
        sds = [float(se[name]) for _, se in fits]
        if not all(np.isfinite(sds)):
            continue
        med, lo, hi = mixture_interval(means, sds, st.weights)
        entry["averaged"] = {"median": med, "ci90": [lo, hi]}


def _add_fusion(result, run, problem, pf, post, use_priors, ls_kw, progress) -> None:
    """Each sensor alone against the fusion: the table and the statements."""
    from .fit._fusion import sensor_contributions

    groups = {rs.name: list(rs.channel_names) for rs in run.rgb_sensors}
    _stage(progress, f"fusion: fitting each of the {_n_instruments(run)} sensors alone...")
    t_fu = perf_counter()
    rep = sensor_contributions(
        problem,
        fused=pf,
        posterior=post,
        use_priors=use_priors,
        groups=groups or None,
        **ls_kw,
    )
    _stage(progress, f"fusion: done in {perf_counter() - t_fu:.1f} s")
    result["identifiability"]["fusion"] = rep.table()
    undetermined = {
        n: e["reason"] for n, e in result["parameters"].items() if e.get("determined") is False
    }
    result["identifiability"]["statements"].extend(rep.statements(undetermined))


def _write_series(out: Path, series) -> None:
    """``series.csv``: the columns on the model steps of the fitted segment."""
    from .io._atomic import atomic_write_text

    atomic_write_text(out / "series.csv", series.to_csv())


def _plain(x):
    """Read-only settings as plain JSON values (mappings → dicts, sequences → lists)."""
    if isinstance(x, Mapping):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    return x


def _write_posterior(out: Path, run, problem, post, result: dict, time=None) -> None:
    """``posterior.nc``: the posterior as ArviZ ``InferenceData`` (atomically; docs/outputs.md).

    Its time axis is the fitted segment's steps in UTC (or ``time``, the problem's steps);
    its attributes hold the run's normalised settings, their SHA-256 and every input file's
    SHA-256.
    """
    import pandas as pd

    from .fit import to_inference_data
    from .io._atomic import atomic_write_with

    if time is None:
        a, b = run.longest_segment
        time = run.time[a:b]
    time = pd.DatetimeIndex(time)
    time = (time.tz_convert("UTC").tz_localize(None) if time.tz is not None else time).to_numpy()
    idata = to_inference_data(
        post,
        problem,
        time=time,
        attrs={
            "invphys_version": result["invphys_version"],
            "run_sha256": run.run_sha256,
            "run_settings": _plain(run.settings),
            "inputs": {i.role: {"path": str(i.path), "sha256": i.sha256} for i in run.inputs},
            "time_zone": "UTC",
        },
    )
    atomic_write_with(out / "posterior.nc", lambda p: idata.to_netcdf(str(p)))
    result["mcmc"]["inference_data"] = "posterior.nc"


def _write_result(out: Path, result: dict, pf, post) -> FitOutcome:
    """``result.json`` (atomically) and the report; the outcome."""
    from .io._atomic import atomic_write_text
    from .report import render_report

    text = json.dumps(result, indent=2, default=json_default)
    atomic_write_text(out / "result.json", text + "\n")
    render_report(out, result=json.loads(text))
    return FitOutcome(result=json.loads(text), fit=pf, posterior=post, folder=out)


def simulate_run(run, out: str | Path, values: Mapping[str, float] | None = None) -> Path:
    """Forward model only: every intermediate quantity of a run as ``simulation.csv``.

    Uses the parameters' initial values (or ``values``). Columns: solar zenith and azimuth
    [rad], each driver on the model step (SI), for each surface the irradiance on its plane,
    the convection coefficient h, every flux of the energy budget, surface and interior
    temperature and the energy residual, and each sensor's predicted signal.
    """
    import jax
    import jax.numpy as jnp
    import pandas as pd

    from .build import build_problem
    from .io._atomic import atomic_write_text
    from .models import solar

    out = check_output_folder(out, run)
    out.mkdir(parents=True, exist_ok=True)
    problem = build_problem(run)
    v = {k: float(p.value) for k, p in problem.params.items()}
    if values:
        v.update({k: float(x) for k, x in values.items()})
    a, b = run.longest_segment
    time = run.time[a:b]
    pos = solar.solar_position(
        time, run.site.latitude, run.site.longitude, run.model.solar_position
    )
    cols: dict[str, np.ndarray] = {
        "solar_zenith": np.asarray(pos["zenith"]),
        "solar_azimuth": np.asarray(pos["azimuth"]),
    }
    for q, arr in run.bridged_drivers().items():
        cols[q] = np.asarray(arr)[a:b]
    scene = problem.scene
    if scene is None:  # build_problem always attaches the scene it built
        raise RuntimeError("build_problem returned a problem without its scene")
    jv = {k: jnp.asarray(x) for k, x in v.items()}
    sims = jax.jit(lambda p: scene.simulate(p))(jv)
    pred = jax.jit(lambda p: scene.predict(p))(jv)
    for srf in scene.surfaces:
        r = sims[srf.name]
        pre = "" if scene.single else f"{srf.name}."
        cols[f"{pre}shortwave_on_plane"] = np.asarray(srf.drivers.shortwave)
        cols[f"{pre}longwave_on_plane"] = np.asarray(srf.drivers.longwave_down)
        for field in (
            "heat_transfer_coefficient",
            "shortwave_absorbed",
            "longwave_absorbed",
            "longwave_emitted",
            "convection",
            "conduction",
            "latent_heat",
            "storage",
            "surface_temperature",
            "interior_temperature",
            "residual",
        ):
            name = "energy_residual" if field == "residual" else field
            cols[f"{pre}{name}"] = _deepest(getattr(r, field))
    for sen, series in pred.items():
        cols[f"predicted_{sen}"] = np.asarray(series)
    df = pd.DataFrame(cols, index=pd.DatetimeIndex(time, name="time"))
    path = out / "simulation.csv"
    atomic_write_text(path, df.to_csv())
    return path


# ------------------------------------------------------------------ colour image stacks
_BODY_COLOUR_COLUMNS = (
    "region", "method", "r", "g", "b", "ratio_21", "ratio_31", "n_pixels", "n_used",
    "n_clipped", "flags",
)  # fmt: skip


def _csv(rows: list[dict], columns) -> str:
    import pandas as pd

    return pd.DataFrame(rows, columns=list(columns)).to_csv(index=False, float_format="%.6g")


def write_body_colour(run, out: str | Path, rows: list[dict] | None = None) -> list[Path]:
    """``invphys body-colour``: the body colour of each labelled region of the run's colour
    stack (eqs. 22–23, plain and robust SVD) written to ``OUT/body_colour.csv`` and
    ``OUT/body_colour.md`` (the paper's table: region, normalised C_b, σ₂/σ₁, σ₃/σ₁),
    each atomically. ``rows``: from :func:`invphys.build.run_body_colour` (computed here
    when ``None``). Returns the paths written."""
    from .build import run_body_colour
    from .io._atomic import atomic_write_text

    out = check_output_folder(out, run)
    rows = run_body_colour(run) if rows is None else rows
    cs = run.colour_videos[0]
    lines = [
        "# Body colour by region",
        "",
        f"Run file `{run.path.name}`, stack `{cs.path.name}` ({cs.encoding}); the normalised "
        "body colour C_b of each region from the uncentred SVD of its pixels (every pixel "
        "and frame), plain and robust (clipped pixels dropped, highlights trimmed). "
        "σ₂/σ₁ measures specular content or colour non-uniformity; σ₃/σ₁ departure from the "
        "two-colour model (clipping, encoded input, mixed materials).",
        "",
        "| region | method | C_b (R, G, B) | σ₂/σ₁ | σ₃/σ₁ | pixels used | clipped | flags |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['region']} | {r['method']} | ({r['r']:.3f}, {r['g']:.3f}, {r['b']:.3f}) | "
            f"{r['ratio_21']:.4f} | {r['ratio_31']:.4f} | {r['n_used']} of {r['n_pixels']} | "
            f"{r['n_clipped']} | {r['flags'] or '—'} |"
        )
    out.mkdir(parents=True, exist_ok=True)
    return [
        atomic_write_text(out / "body_colour.csv", _csv(rows, _BODY_COLOUR_COLUMNS)),
        atomic_write_text(out / "body_colour.md", "\n".join(lines) + "\n"),
    ]


def fit_run_colour_maps(run, out: str | Path, **overrides: Any):
    """``invphys fit-pixels`` on a colour stack: the per-pixel (and per-region) fit of
    :func:`invphys.build.fit_run_colour`, written to ``OUT/maps.nc`` (and, with labels,
    ``OUT/regions.csv``: each region's shared values and standard errors), atomically.
    Returns ``(maps, paths)``."""
    from .build import fit_run_colour
    from .io import write_maps
    from .io._atomic import atomic_write_text

    out = check_output_folder(out, run)
    maps = fit_run_colour(run, **overrides)
    out.mkdir(parents=True, exist_ok=True)
    paths = [
        write_maps(
            maps, out / "maps.nc", attrs={"run_file": str(run.path), "run_sha256": run.run_sha256}
        )
    ]
    r = maps.regions
    if r is not None:
        rows = []
        for j, lab in enumerate(r.labels):
            row: dict[str, Any] = {"region": int(lab), "status": int(r.status[j])}
            for k in r.values:
                row[k] = float(r.values[k][j])
                row[f"{k}_stderr"] = float(r.stderr[k][j])
            row.update(n_pixels=int(r.n_pixels[j]), rmse=float(r.rmse[j]))
            rows.append(row)
        cols = ["region", "status"]
        cols += [c for k in r.values for c in (k, f"{k}_stderr")] + ["n_pixels", "rmse"]
        paths.append(atomic_write_text(out / "regions.csv", _csv(rows, cols)))
    return maps, paths
