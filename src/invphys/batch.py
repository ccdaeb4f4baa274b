"""Many runs, many machines: independent fits handed to Dask.

Each run file is an independent fit, so a batch is a Dask ``map`` over run files — invphys
does not invent a job system. The scheduler is a local Dask cluster sized to the machine
by default, or any running ``dask scheduler`` (``--scheduler tcp://host:8786``) whose
workers were started elsewhere (``dask worker tcp://host:8786`` on each machine, each with
invphys installed and the run files and logs at the same paths).

A batch is resumable: a run whose ``result.json`` already exists with the same
``run_sha256`` and the same SHA-256 of every input file is skipped. A run that fails is
reported with its message and does not stop the others. ``batch.csv`` (written atomically)
and a terminal table list every run, its status, its key estimates and its report.
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any, cast

__all__ = [
    "BatchRow",
    "fit_one",
    "fit_pixels_tiled",
    "format_table",
    "result_folder_names",
    "run_batch",
    "tile_rows",
    "up_to_date",
]

_DIST_HINT = 'invphys batch needs Dask: pip install "invphys[dist]"'


@dataclasses.dataclass(frozen=True)
class BatchRow:
    """One run of a batch: where it came from, what happened, what it found."""

    run: str
    folder: str
    status: str  # "ok", "skipped", "failed" (bad input), "error" (internal)
    message: str
    seconds: float
    converged: bool | None = None
    estimates: str = ""
    report: str = ""


def result_folder_names(paths: Sequence[Path]) -> list[str]:
    """Distinct result-folder names for run files: the stem, or parent_stem on a clash."""
    stems = [p.stem for p in paths]
    out = []
    for p, s in zip(paths, stems, strict=True):
        out.append(s if stems.count(s) == 1 else f"{p.parent.name}_{s}")
    if len(set(out)) != len(out):  # still clashing: number them
        out = [f"{i:03d}_{n}" for i, n in enumerate(out)]
    return out


def up_to_date(run, folder: Path, mcmc: bool | None = None) -> bool:
    """True when ``folder/result.json`` was made from exactly these settings and inputs, and
    holds every stage asked for: a result without a posterior is not up to date for a run
    that samples one (``mcmc``: as for :func:`invphys.workflow.fit_run`)."""
    path = Path(folder) / "result.json"
    if not path.is_file():
        return False
    try:
        old = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return False
    if old.get("run_sha256") != run.run_sha256:
        return False
    theirs = sorted((i.get("role"), i.get("sha256")) for i in old.get("inputs", []))
    ours = sorted((i.role, i.sha256) for i in run.inputs)
    wants_posterior = run.mcmc.enabled if mcmc is None else mcmc
    return theirs == ours and (bool(old.get("mcmc")) or not wants_posterior)


def _summarise(result: dict) -> tuple[bool | None, str]:
    parts = []
    for name, p in result.get("parameters", {}).items():
        if p.get("fixed") or name.startswith(("sigma_", "rho_")) or p.get("value") is None:
            continue
        se = p.get("stderr")
        parts.append(f"{name}={p['value']:.4g}" + (f"±{se:.2g}" if se else ""))
    mcmc = result.get("mcmc")
    converged = result.get("fit", {}).get("converged")
    if mcmc:
        converged = bool(converged and mcmc.get("converged"))
    return converged, " ".join(parts)


def fit_one(
    run_path: str,
    folder: str,
    mcmc: bool | None = None,
    seed: int | None = None,
    force: bool = False,
) -> BatchRow:
    """Fit one run file into ``folder`` (runs on a Dask worker; never raises).

    The compiled programs of the fit are dropped when it ends (``jax.clear_caches``): the
    next run file's problem is another program, and a worker that kept them all would grow
    without bound and, after some thousands of them, exhaust the kernel's memory-map limit
    (``vm.max_map_count``), where XLA's compiler aborts the process."""
    import jax

    jax.config.update("jax_enable_x64", True)
    try:
        return _fit_one(run_path, folder, mcmc, seed, force)
    finally:
        jax.clear_caches()


def _fit_one(run_path: str, folder: str, mcmc, seed, force) -> BatchRow:
    t0 = time.perf_counter()
    from .build import load_run
    from .io import InputError

    try:
        run = load_run(run_path)
        if not force and up_to_date(run, Path(folder), mcmc):
            result = json.loads((Path(folder) / "result.json").read_text(encoding="utf-8"))
            converged, est = _summarise(result)
            return BatchRow(
                run_path,
                folder,
                "skipped",
                "up to date (same settings and inputs)",
                time.perf_counter() - t0,
                converged,
                est,
                str(Path(folder) / "report.html"),
            )
        from .fit import ChainFileError
        from .workflow import check_chain, fit_run

        try:  # a batch folder's old chain that belongs to another run is replaced
            check_chain(run, folder, mcmc=mcmc, seed=seed)
            restart = False
        except ChainFileError:
            restart = True
        outcome = fit_run(run, folder, mcmc=mcmc, seed=seed, progress=False, restart=restart)
        converged, est = _summarise(outcome.result)
        msg = "; ".join(outcome.result.get("warnings", [])[:2]) or "fitted"
        return BatchRow(
            run_path,
            folder,
            "ok",
            msg,
            time.perf_counter() - t0,
            converged,
            est,
            str(Path(folder) / "report.html"),
        )
    except (InputError, FileNotFoundError, ValueError) as e:
        return BatchRow(run_path, folder, "failed", str(e), time.perf_counter() - t0)
    except Exception as e:  # noqa: BLE001 - one bad run must not stop the batch
        return BatchRow(
            run_path, folder, "error", f"{type(e).__name__}: {e}", time.perf_counter() - t0
        )


def _client(scheduler: str | None, workers: int | None):
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise ImportError(_DIST_HINT) from None
    if scheduler:
        return Client(scheduler), None
    n = workers or os.cpu_count() or 1
    # ":0": the dashboard on a free port. (None means the default :8787 when bokeh is
    # installed, and a second cluster on the machine then warns that the port is taken.)
    cluster = LocalCluster(
        n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0"
    )
    return Client(cluster), cluster


def run_batch(
    run_paths: Iterable[str | Path],
    out: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    mcmc: bool | None = None,
    seed: int | None = None,
    force: bool = False,
    progress: bool = True,
) -> list[BatchRow]:
    """Fit every run file on a Dask cluster; write ``out/<run>/`` and ``out/batch.csv``.

    Parameters
    ----------
    run_paths
        Run files.
    out
        Batch folder: one result folder per run, plus ``batch.csv``.
    scheduler
        Address of a running Dask scheduler; ``None`` starts a local cluster.
    workers
        Local cluster size (default: the machine's CPU count).
    mcmc, seed
        Passed to each fit (default: each run file's settings).
    force
        Refit runs that are up to date.
    progress
        A progress bar over runs.

    Returns
    -------
    One :class:`BatchRow` per run, in the order given.
    """
    import pandas as pd

    from .io._atomic import atomic_write_text

    paths = [Path(p).resolve() for p in run_paths]
    if not paths:
        raise ValueError("invphys batch: no run files given (pass RUN.toml files or --glob)")
    missing = [str(p) for p in paths if not p.is_file()]
    if missing:
        raise FileNotFoundError(f"no such run file(s): {', '.join(missing)}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    folders = [str(out / n) for n in result_folder_names(paths)]
    client, cluster = _client(scheduler, workers)
    try:
        from dask.distributed import as_completed
        from tqdm.auto import tqdm

        futures = client.map(
            fit_one, [str(p) for p in paths], folders, mcmc=mcmc, seed=seed, force=force, pure=False
        )
        index = {f.key: i for i, f in enumerate(futures)}
        rows: list[BatchRow | None] = [None] * len(futures)
        with tqdm(
            total=len(futures), disable=not progress, desc="invphys batch", unit="run"
        ) as bar:
            for fut in as_completed(futures):
                i = index[fut.key]
                try:
                    rows[i] = fut.result()
                except Exception as e:  # noqa: BLE001 - a worker died: report, go on
                    rows[i] = BatchRow(
                        str(paths[i]),
                        folders[i],
                        "error",
                        f"worker failure: {type(e).__name__}: {e}",
                        0.0,
                    )
                bar.update(1)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    done = [r for r in rows if r is not None]
    if len(done) != len(rows):  # as_completed yields every future, so each row is set
        raise RuntimeError("invphys batch: a run returned no result row")
    table = pd.DataFrame([dataclasses.asdict(r) for r in done])
    atomic_write_text(out / "batch.csv", table.to_csv(index=False))
    return done


def format_table(rows: Sequence[BatchRow]) -> str:
    """A terminal table of a batch."""
    lines = [f"{'run':<28} {'status':<8} {'conv.':<5} {'s':>6}  estimates / message"]
    for r in rows:
        conv = "—" if r.converged is None else ("yes" if r.converged else "NO")
        detail = r.estimates if r.status in ("ok", "skipped") else r.message
        lines.append(
            f"{Path(r.folder).name[:28]:<28} {r.status:<8} {conv:<5} {r.seconds:6.1f}  {detail[:110]}"
        )
    n_ok = sum(r.status in ("ok", "skipped") for r in rows)
    lines.append(
        f"{n_ok} of {len(rows)} runs have results; "
        f"{sum(r.status == 'skipped' for r in rows)} were already up to date"
    )
    return "\n".join(lines)


# ------------------------------------------------------------------------------------------
# A large video split into tiles of rows across Dask workers
# ------------------------------------------------------------------------------------------
def _fit_tile(run_path: str, rows: tuple[int, int], chunk_size: int, dtype: str) -> dict:
    """Fit the pixels of rows ``[a, b)`` of a run's video (on a worker); NumPy slices back."""
    import jax
    import numpy as np

    jax.config.update("jax_enable_x64", True)
    from .build import fit_run_pixels, load_run, run_pixel_inputs

    run = load_run(run_path)
    inp = run_pixel_inputs(run)
    ny, nx = inp["observation"].shape[1:]
    a, b = rows
    tile = np.zeros((ny, nx), bool)
    tile[a:b] = True
    if inp["mask"] is not None:
        tile &= np.asarray(inp["mask"], bool)
    maps = fit_run_pixels(run, mask=tile, chunk_size=chunk_size, dtype=dtype)
    cut = slice(a, b)
    return {
        "rows": rows,
        "values": {k: np.asarray(v)[cut] for k, v in maps.values.items()},
        "stderr": {k: np.asarray(v)[cut] for k, v in maps.stderr.items()},
        "status": np.asarray(maps.status)[cut],
        "rmse": np.asarray(maps.rmse)[cut],
        "n_valid": np.asarray(maps.n_valid)[cut],
        "n_saturated": np.asarray(maps.n_saturated)[cut],
        "meta": {
            "free": maps.free,
            "units": dict(maps.units),
            "data_unit": maps.data_unit,
            "sensor": maps.sensor,
            "n_chunks": maps.n_chunks,
            "shape": maps.shape,
        },
    }


def tile_rows(ny: int, tiles: int) -> list[tuple[int, int]]:
    """Split ``ny`` rows into ``tiles`` contiguous, nearly equal ``(start, stop)`` ranges."""
    tiles = max(1, min(int(tiles), ny))
    edges = [round(i * ny / tiles) for i in range(tiles + 1)]
    return [(edges[i], edges[i + 1]) for i in range(tiles) if edges[i + 1] > edges[i]]


def fit_pixels_tiled(
    run_path: str | Path,
    *,
    tiles: int,
    scheduler: str | None = None,
    workers: int | None = None,
    chunk_size: int = 2048,
    dtype: str = "float64",
):
    """:func:`invphys.fit.fit_pixels` of a run's video split into row tiles across Dask.

    Every pixel is an independent fit, so the joined maps equal a single-process run's
    (tested to 1e-8 relative). Each worker reads the run file and the video itself (they
    must be at the same path on every worker) and returns its rows of the maps.

    Parameters
    ----------
    run_path
        A run file with a video sensor.
    tiles
        Number of row tiles.
    scheduler, workers
        As for :func:`run_batch`.
    chunk_size, dtype
        Passed to :func:`~invphys.fit.fit_pixels` on each worker.

    Returns
    -------
    :class:`invphys.fit.PixelMaps` of the whole image.
    """
    import numpy as np

    from .build import load_run
    from .fit._pixels import PixelMaps
    from .io._video import read_video

    run_path = str(Path(run_path).resolve())
    run = load_run(run_path)
    if not run.videos:
        raise ValueError(f"{run_path}: no video sensor to tile (docs/run-files.md)")
    ny = read_video(run.videos[0].path).values.shape[1]
    ranges = tile_rows(ny, tiles)
    client, cluster = _client(scheduler, workers)
    try:
        futs = [
            client.submit(_fit_tile, run_path, r, chunk_size, dtype, pure=False) for r in ranges
        ]
        # dask types gather() for both sync and async clients; this one is synchronous
        parts = cast("list[dict[str, Any]]", client.gather(futs))
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    meta = parts[0]["meta"]
    shape = meta["shape"]

    def join(get: Callable[[dict[str, Any]], Any], dtype_: Any = float) -> np.ndarray:
        out = np.empty(shape, dtype=dtype_)
        for p in parts:
            a, b = p["rows"]
            out[a:b] = get(p)
        return out

    names = list(parts[0]["values"])
    return PixelMaps(
        values={n: join(lambda p, n=n: p["values"][n]) for n in names},
        stderr={n: join(lambda p, n=n: p["stderr"][n]) for n in names},
        status=join(lambda p: p["status"], np.asarray(parts[0]["status"]).dtype),
        rmse=join(lambda p: p["rmse"]),
        n_valid=join(lambda p: p["n_valid"], np.asarray(parts[0]["n_valid"]).dtype),
        n_saturated=join(lambda p: p["n_saturated"], np.asarray(parts[0]["n_saturated"]).dtype),
        free=tuple(meta["free"]),
        units=meta["units"],
        data_unit=meta["data_unit"],
        sensor=meta["sensor"],
        n_chunks=sum(p["meta"]["n_chunks"] for p in parts),
    )
