"""The ``invphys`` command.

Exit status: 0 on success (warnings go into the result), 2 on bad input (a message that
names the file and what was wrong, no traceback), 1 on an internal error.
"""

from __future__ import annotations

import argparse
import sys

__all__ = ["main"]


class UsageError(Exception):
    """Bad input from the user: printed without a traceback, exit status 2."""


def _seed(text: str) -> int:
    """``--seed``: an integer in NumPy's seed range, checked before anything runs."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer; found {text!r}") from None
    if not 0 <= v < 2**32:
        raise argparse.ArgumentTypeError(
            f"expected an integer in [0, 4294967295] (NumPy's seed range); found {v}"
        )
    return v


def _enable_x64() -> None:
    import jax

    jax.config.update("jax_enable_x64", True)


#: The environment variable that limits the CPU devices (cores) the command uses.
THREADS_ENV = "INVPHYS_THREADS"


def _threads(text: str) -> int:
    """``--threads`` / ``INVPHYS_THREADS``: a positive integer."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer; found {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer; found {v}")
    return v


def host_devices(threads: int | None = None) -> int | None:
    """Before JAX starts its CPU backend: one CPU device per usable core, so that the batched
    fits (pixels, problems) split their lanes over every core (invphys.fit's module
    docstring). ``threads`` (``--threads``), else ``INVPHYS_THREADS``, else the cores this
    process may run on (``os.sched_getaffinity``). Left alone when ``XLA_FLAGS`` names a
    device count already. The setting is JAX's ``jax_num_cpu_devices`` of this process only
    (Dask workers of ``--tiles`` / ``batch`` keep one device each). Returns the device count
    set, or None when none was."""
    import os

    if "xla_force_host_platform_device_count" in os.environ.get("XLA_FLAGS", ""):
        return None
    if os.environ.get("JAX_NUM_CPU_DEVICES"):
        return None
    if threads is None and os.environ.get(THREADS_ENV):
        try:
            threads = _threads(os.environ[THREADS_ENV])
        except argparse.ArgumentTypeError as e:
            raise UsageError(f"{THREADS_ENV}: {e}") from None
    if threads is None:
        threads = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None
        threads = threads or os.cpu_count() or 1
    import jax

    try:
        jax.config.update("jax_num_cpu_devices", int(threads))
    except RuntimeError:  # JAX already started (main() called from a running program)
        return None
    return int(threads)


def _cmd_demo(args: argparse.Namespace) -> int:
    from .demo import run_demo

    return run_demo(out=args.out, quiet=args.quiet, seed=args.seed, all_variants=args.all_variants)


def _load(path):
    from .build import load_run
    from .internal._errors import InputError

    try:
        return load_run(path)
    except InputError as e:
        raise UsageError(str(e)) from None


def _cmd_fit(args: argparse.Namespace) -> int:
    from .workflow import fit_run

    run = _load(args.run)
    if not run.sensors and not run.rgb_sensors and (run.videos or run.colour_videos):
        raise UsageError(
            f"{run.path}: [[sensors]]: the run has only image stacks; fit them with "
            "`invphys fit-pixels` (and `invphys body-colour` for a colour stack's regions)"
        )
    out = args.out or run.output.dir
    mcmc = False if args.no_mcmc else None
    outcome = fit_run(
        run, out, mcmc=mcmc, seed=args.seed, progress=not args.quiet, restart=args.restart
    )
    if not args.quiet:
        _print_summary(outcome.result, out)
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    from .workflow import describe_run

    run = _load(args.run)
    text = describe_run(run, args.out, mcmc=False if args.no_mcmc else None)
    if not args.quiet:
        print(text)
        print("invphys check: every load-time check passed")
    return 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    from .workflow import simulate_run

    run = _load(args.run)
    out = args.out or run.output.dir
    path = simulate_run(run, out)
    if not args.quiet:
        print(f"invphys simulate: wrote {path}")
    return 0


def _cmd_fit_pixels(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .build import fit_run_pixels, run_pixel_inputs
    from .internal._errors import InputError
    from .io import write_maps

    run = _load(args.run)
    out = Path(args.out or run.output.dir)
    from .workflow import check_output_folder

    check_output_folder(out, run)
    if run.colour_videos and not run.videos:
        if args.tiles or args.dtype != "float64":
            raise UsageError(
                f"{run.path}: --tiles and --dtype are for thermal videos; a colour stack is "
                "fitted in one process in float64"
            )
        return _fit_colour_pixels(run, out, args)
    try:
        if args.tiles:
            from .batch import fit_pixels_tiled

            maps = fit_pixels_tiled(
                run.path,
                tiles=args.tiles,
                scheduler=args.scheduler,
                workers=args.workers,
                chunk_size=args.chunk_size,
                dtype=args.dtype,
            )
        else:
            inputs = run_pixel_inputs(run)
            if inputs["counts"]["out_of_range"] and not args.quiet:
                print(
                    f"invphys: warning: {inputs['counts']['out_of_range']} value(s) of "
                    f"{inputs['video_sensor'].path} outside the physical range are left out",
                    file=sys.stderr,
                )
            maps = fit_run_pixels(
                run,
                inputs=inputs,
                chunk_size=args.chunk_size,
                dtype=args.dtype,
            )
    except (InputError, ImportError) as e:
        raise UsageError(str(e)) from None
    path = write_maps(
        maps, out / "maps.nc", attrs={"run_file": str(run.path), "run_sha256": run.run_sha256}
    )
    if not args.quiet:
        c = ", ".join(f"{v} {k.lower().replace('_', ' ')}" for k, v in maps.counts().items() if v)
        print(f"invphys fit-pixels: {maps.shape[0]} x {maps.shape[1]} pixels: {c}")
        print(f"wrote {path}")
    return 0


def _fit_colour_pixels(run, out, args) -> int:
    from .internal._errors import InputError
    from .workflow import fit_run_colour_maps

    try:
        maps, paths = fit_run_colour_maps(run, out, chunk_size=args.chunk_size)
    except (InputError, ImportError) as e:
        raise UsageError(str(e)) from None
    if not args.quiet:
        c = ", ".join(f"{v} {k.lower().replace('_', ' ')}" for k, v in maps.counts().items() if v)
        print(f"invphys fit-pixels: {maps.shape[0]} x {maps.shape[1]} colour pixels: {c}")
        r = maps.regions
        if r is not None and "roughness" in r.values:
            for j, lab in enumerate(r.labels):
                v, e = r.values["roughness"][j], r.stderr["roughness"][j]
                print(f"  region {lab}: roughness {v:.4f} ± {e:.4f} ({r.n_pixels[j]} pixels)")
        for p in paths:
            print(f"wrote {p}")
    return 0


def _cmd_body_colour(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .internal._errors import InputError
    from .workflow import write_body_colour

    run = _load(args.run)
    out = Path(args.out or run.output.dir)
    try:
        paths = write_body_colour(run, out)
    except InputError as e:
        raise UsageError(str(e)) from None
    if not args.quiet:
        print((paths[1]).read_text(encoding="utf-8"))
        for p in paths:
            print(f"wrote {p}")
    return 0


def _print_summary(result: dict, out) -> None:
    """Print :func:`invphys.report.format_summary`."""
    from .report import format_summary

    print(format_summary(result, out))


def _cmd_batch(args: argparse.Namespace) -> int:
    import glob as _glob

    paths = list(args.runs)
    if args.glob:
        paths += sorted(_glob.glob(args.glob))
    if not paths:
        raise UsageError("batch: give run files (RUN.toml ...) or --glob 'runs/*.toml'")
    try:
        from .batch import format_table, run_batch

        rows = run_batch(
            paths,
            args.out,
            scheduler=args.scheduler,
            workers=args.workers,
            mcmc=False if args.no_mcmc else None,
            seed=args.seed,
            force=args.force,
            progress=not args.quiet,
        )
    except ImportError as e:
        raise UsageError(str(e)) from None
    if not args.quiet:
        print(format_table(rows))
        print(f"wrote {args.out}/batch.csv")
    bad = [r for r in rows if r.status in ("failed", "error")]
    if bad:
        print(
            f"invphys batch: {len(bad)} of {len(rows)} run(s) failed: "
            + ", ".join(str(r.run) for r in bad[:5])
            + (" ..." if len(bad) > 5 else "")
            + f" (their messages are in {args.out}/batch.csv)",
            file=sys.stderr,
        )
        return 1
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from .report import ResultFolderError, render_report

    try:
        md, html = render_report(args.folder)
    except ResultFolderError as e:
        raise UsageError(str(e)) from None
    if not args.quiet:
        print(f"invphys report: wrote {md} and {html}")
    return 0


def _add_body_colour(sub) -> None:
    """The ``body-colour`` subcommand."""
    bcol = sub.add_parser(
        "body-colour",
        help="body colour of each labelled region of a colour stack (SVD, eqs. 22-23)",
        description=(
            'For the run file\'s colour stack ([[sensors]] kind = "rgb" with video and '
            "labels), the normalised body colour C_b of each labelled region by the plain "
            "and the robust uncentred SVD of its pixels, with the sigma2/sigma1 and "
            "sigma3/sigma1 checks; written to OUT/body_colour.csv and OUT/body_colour.md."
        ),
    )
    bcol.add_argument("run", metavar="RUN.toml", help="the run file (with a colour stack)")
    bcol.add_argument("--out", help="output folder (default: the run file's [output] dir)")
    bcol.add_argument("--quiet", action="store_true", help="print nothing on success")
    bcol.set_defaults(func=_cmd_body_colour)


def _add_threads(parser) -> None:
    parser.add_argument(
        "--threads",
        type=_threads,
        default=None,
        help="CPU cores to use (default: every usable core, or INVPHYS_THREADS)",
    )


def _add_demo(sub) -> None:
    """The ``demo`` subcommand."""
    demo = sub.add_parser(
        "demo",
        help="run the embedded real example (SURFRAD Alamosa, 2016-01-01) end to end",
        description="Run the embedded SURFRAD Alamosa day end to end and write its outputs.",
    )
    demo.add_argument("--out", default="invphys-demo", help="output folder (default: %(default)s)")
    demo.add_argument("--seed", type=_seed, default=0, help="random seed (default: %(default)s)")
    demo.add_argument("--quiet", action="store_true", help="no progress bars or summary")
    demo.add_argument(
        "--all-variants",
        action="store_true",
        help="add the soil-column structure (soil column, cyclic spin-up, zenith albedo, "
        "pyrgeometer offset) to the variants table: two more fits, several minutes",
    )
    _add_threads(demo)
    demo.set_defaults(func=_cmd_demo)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``invphys`` command (``--help`` on every subcommand)."""
    from ._version import __version__

    parser = argparse.ArgumentParser(
        prog="invphys",
        description=(
            "Estimate physical parameters of real surfaces (albedo, emissivity, R-value, ...) "
            "from sensor logs and weather, with honest uncertainty."
        ),
    )
    parser.add_argument("--version", action="version", version=f"invphys {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    _add_demo(sub)

    fit = sub.add_parser(
        "fit",
        help="fit the parameters a run file describes; write result.json and a report",
        description=(
            "Validate RUN.toml and its logs, fit the free parameters (best fit with Laplace "
            "uncertainty, then posterior sampling unless --no-mcmc) and write the result "
            "folder: result.json, report.html, report.md, figures/, series.csv, chain.h5."
        ),
    )
    fit.add_argument("run", metavar="RUN.toml", help="the run file")
    fit.add_argument("--out", help="result folder (default: the run file's [output] dir)")
    fit.add_argument("--no-mcmc", action="store_true", help="best fit and Laplace only")
    fit.add_argument("--seed", type=_seed, default=None, help="sampler seed (default: run file)")
    fit.add_argument("--quiet", action="store_true", help="no progress bars or summary")
    fit.add_argument(
        "--restart",
        action="store_true",
        help="start a new chain.h5 instead of continuing the one in the result folder "
        "(needed when it belongs to another run: other settings, input files or code)",
    )
    _add_threads(fit)
    fit.set_defaults(func=_cmd_fit)

    chk = sub.add_parser(
        "check",
        help="run every load-time check of RUN.toml and say what a fit would use",
        description=(
            "Read RUN.toml and its logs, and run every check `invphys fit` makes before "
            "fitting (the run file, the logs, the output folder, an existing chain.h5, enough "
            "usable observations for the free parameters); print the window, steps, "
            "segments, free parameters, sensors, sampler and warnings. Fits nothing, writes "
            "nothing. Exit status 2 with the message when a check fails."
        ),
    )
    chk.add_argument("run", metavar="RUN.toml", help="the run file")
    chk.add_argument("--out", help="the result folder to check (default: [output] dir)")
    chk.add_argument("--no-mcmc", action="store_true", help="as `invphys fit --no-mcmc`")
    chk.add_argument("--quiet", action="store_true", help="print nothing on success")
    chk.set_defaults(func=_cmd_check)

    sim = sub.add_parser(
        "simulate",
        help="forward model only: every intermediate quantity as CSV",
        description=(
            "Run the forward model of RUN.toml with the parameters' initial values and write "
            "simulation.csv: solar position, drivers, irradiance on each plane, h, every flux, "
            "surface and interior temperature, energy residual and each sensor's prediction."
        ),
    )
    sim.add_argument("run", metavar="RUN.toml", help="the run file")
    sim.add_argument("--out", help="output folder (default: the run file's [output] dir)")
    sim.add_argument("--quiet", action="store_true", help="print nothing on success")
    sim.set_defaults(func=_cmd_simulate)

    batch = sub.add_parser(
        "batch",
        help="fit many run files in parallel on Dask (local cluster or a scheduler)",
        description=(
            "Fit many run files, each an independent fit, on a Dask cluster: a local one sized "
            "to the machine by default, or a running scheduler (--scheduler tcp://host:8786). "
            "Runs whose result.json matches their settings and input SHA-256s are skipped; a "
            "failing run is reported and does not stop the others. Writes OUT/<run>/ for each "
            'run and OUT/batch.csv. Needs the optional extra: pip install "invphys[dist]".'
        ),
    )
    batch.add_argument("runs", nargs="*", metavar="RUN.toml", help="run files")
    batch.add_argument("--glob", help="a glob pattern of run files, e.g. 'runs/*.toml'")
    batch.add_argument("--out", default="invphys-batch", help="batch folder (default: %(default)s)")
    batch.add_argument("--scheduler", help="address of a running dask scheduler")
    batch.add_argument("--workers", type=int, help="local cluster workers (default: CPU count)")
    batch.add_argument("--no-mcmc", action="store_true", help="best fits and Laplace only")
    batch.add_argument("--seed", type=_seed, default=None, help="sampler seed (default: run files)")
    batch.add_argument("--force", action="store_true", help="refit runs that are up to date")
    batch.add_argument("--quiet", action="store_true", help="no progress bar or table")
    batch.set_defaults(func=_cmd_batch)

    fpx = sub.add_parser(
        "fit-pixels",
        help="fit every pixel of a thermal video or a colour stack independently; write maps.nc",
        description=(
            "Fit the run file's video sensor ([[sensors]] with video = FILE: a (time, y, x) "
            "stack in NetCDF, NPZ or HDF5) pixel by pixel with the run's model and weather "
            "log, and write OUT/maps.nc: each free parameter and its _stderr on (y, x), "
            "status (codes in the file's attributes), rmse, n_valid, n_saturated. A colour "
            'stack ([[sensors]] kind = "rgb" with video) gives maps of the band '
            "reflectances, specular_reflectance and roughness (or shininess), n_dark and, "
            "with labels, each region's shared fit (also in OUT/regions.csv)."
        ),
    )
    fpx.add_argument("run", metavar="RUN.toml", help="the run file (with a video sensor)")
    fpx.add_argument("--out", help="output folder (default: the run file's [output] dir)")
    fpx.add_argument(
        "--chunk-size",
        type=int,
        default=None,
        help="pixels per batched solve (default: 256 on a CPU, 2048 on an accelerator)",
    )

    fpx.add_argument(
        "--dtype",
        choices=("float64", "float32"),
        default="float64",
        help="forward-model precision (default: %(default)s)",
    )
    fpx.add_argument(
        "--tiles",
        type=int,
        default=None,
        help="split the video into this many row tiles across Dask workers (needs "
        "invphys[dist]); the joined maps equal a single-process run's",
    )
    fpx.add_argument("--workers", type=int, help="local Dask workers for --tiles")
    fpx.add_argument("--scheduler", help="a running dask scheduler's address for --tiles")
    fpx.add_argument("--quiet", action="store_true", help="print nothing on success")
    _add_threads(fpx)
    fpx.set_defaults(func=_cmd_fit_pixels)

    _add_body_colour(sub)

    report = sub.add_parser(
        "report",
        help="re-render report.md and report.html from a result folder",
        description=(
            "Re-render report.md and report.html from DIR/result.json and the figures beside "
            "it. An incomplete folder, or one written by another version, is an error."
        ),
    )
    report.add_argument("folder", metavar="DIR", help="a result folder written by invphys")
    report.add_argument("--quiet", action="store_true", help="print nothing on success")
    report.set_defaults(func=_cmd_report)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``invphys`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        if argv is None:  # run as the command (not main([...]) from a running program)
            host_devices(getattr(args, "threads", None))
        _enable_x64()
        return int(args.func(args) or 0)
    except UsageError as e:
        print(f"invphys: error: {e}", file=sys.stderr)
        return 2
    except (FileNotFoundError, ValueError) as e:
        print(f"invphys: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("invphys: interrupted", file=sys.stderr)
        return 130
    except Exception as e:  # noqa: BLE001 - the last resort: an internal error
        print(f"invphys: internal error: {type(e).__name__}: {e}", file=sys.stderr)
        print("invphys: please report this with the command you ran", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
