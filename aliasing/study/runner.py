"""Running a study: content-hashed cells cached on disk, local processes or a Dask cluster.

Layout of a results directory::

    RESULTS/
      study.json         the study as run (axes, filters, tolerances)
      cells/KEY.json     one finished cell each, written atomically (temporary file, then rename)
      results.csv        the tidy table, one row per cell (rebuilt from cells/ at the end)
      results.parquet
      frames/KEY.png     optional frames (metrics.save_frames = true)
      .lock              held while a study writes here

A re-run computes only the cells whose key is missing; a run killed at any point loses at most the
scenarios in flight, and the next run resumes from the cells on disk.
"""

from __future__ import annotations

import dataclasses
import fcntl
import json
import os
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from aliasing.atomic import atomic_path, write_atomic

if TYPE_CHECKING:
    import pandas

from aliasing.errors import AliasingError, ResultsError
from aliasing.study.cells import cell_key, run_scenario

__all__ = ["run_study", "write_atomic", "load_results", "ResultsError"]


def _prepare(out: Path):
    try:
        (out / "cells").mkdir(parents=True, exist_ok=True)
        probe = out / ".write-test"
        probe.write_text("ok")
        probe.unlink()
    except OSError as e:
        raise ResultsError(f"results directory {str(out)!r} is not writable ({e.strerror}); choose another -o/--output") from None
    lock = open(out / ".lock", "w")
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        lock.close()
        raise ResultsError(f"results directory {str(out)!r} is in use by another study (its .lock is held); wait or use another -o") from None
    return lock


def _study_json(study) -> str:
    d = dataclasses.asdict(study)
    d["filters"] = [{"name": f.name, "label": f.label, "options": dataclasses.asdict(f.options)} for f in study.filters]
    return json.dumps(d, indent=2, sort_keys=True, default=float)


def _task(study, scenario, filters, frames_dir, full=False):
    """What a worker runs: one scenario's missing cells. Returns ([(key, row)], what the worker
    still compiled before its first cell: empty when the compile step covered everything)."""
    from aliasing.study.warmup import ensure_warm

    late = ensure_warm(study)
    rows = run_scenario(study, scenario, filters, frames_dir=frames_dir, full=full)
    return [(cell_key(study, scenario, f), r) for f, r in zip(filters, rows)], late


def _init_worker(threads: int):
    import numba

    numba.set_num_threads(max(1, threads))


def _compile_kernels(study, pool, progress: bool) -> list[str]:
    """Compile the study's kernels before any cell runs (`aliasing.study.warmup`): what all
    methods share in this process, then the methods' groups on the pool's processes (two cores
    compile at once), each kernel once. On later runs this only loads numba's cache (a second or
    two). Returns the names of the functions compiled, one entry per compile."""
    from tqdm import tqdm

    from aliasing.study import warmup

    units = warmup.units_for(study)
    log = warmup.compile_log()
    before = len(log.compiled)
    bar = tqdm(total=1 + len(units), desc="kernels (compiled on the first run only)", unit="group", disable=not progress,
               file=sys.stderr, leave=False)
    warmup.prepare(study)
    bar.update(1)
    compiled = log.compiled[before:]
    if pool is None:
        for unit in units:
            compiled += warmup.compile_unit(study, unit)[0]
            bar.update(1)
    else:
        for fut in as_completed([pool.submit(warmup.compile_unit, study, unit) for unit in units]):
            compiled += fut.result()[0]
            bar.update(1)
    bar.close()
    return compiled


def _json_row(row: dict) -> str:
    def conv(v):
        if isinstance(v, (np.floating, float)):
            v = float(v)
            return v if np.isfinite(v) else str(v)
        if isinstance(v, np.integer):
            return int(v)
        return v

    return json.dumps({k: conv(v) for k, v in row.items()}, sort_keys=True)


def run_study(study, out, *, workers: int | None = None, scheduler: str | None = None, progress: bool = True,
              full: bool = False) -> "pandas.DataFrame":
    """Run the study's missing cells into ``out`` and return the full results table.

    ``workers``: local processes (default: all cores); ``scheduler``: a Dask scheduler address
    (``tcp://HOST:PORT``) to run the scenarios on that cluster instead; ``full``: force every
    effect on instead of following the plan (for the planner's benchmark).
    """
    from tqdm import tqdm

    out = Path(out)
    lock = _prepare(out)
    try:
        write_atomic(out / "study.json", _study_json(study))
        frames_dir = None
        if study.save_frames:
            frames_dir = out / "frames"
            frames_dir.mkdir(exist_ok=True)
        tasks = []
        all_keys = []
        for scenario in study.scenarios():
            missing = []
            for f in study.filters:
                key = cell_key(study, scenario, f)
                all_keys.append(key)
                if not (out / "cells" / f"{key}.json").exists():
                    missing.append(f)
            if missing:
                tasks.append((scenario, missing))
        n_cells = sum(len(m) for _, m in tasks)
        bar = tqdm(total=n_cells, desc=f"study {study.name}", unit="cell", disable=not progress, file=sys.stderr)

        compiled = {"step": [], "workers": []}

        def done(answer):
            results, late = answer
            compiled["workers"] += late
            for key, row in results:
                write_atomic(out / "cells" / f"{key}.json", _json_row(row))
            bar.update(len(results))

        if tasks and scheduler:
            from dask.distributed import Client, as_completed as dask_completed

            with Client(scheduler) as client:
                futures = [client.submit(_task, study, s, f, frames_dir, full, pure=False) for s, f in tasks]
                for fut in dask_completed(futures):
                    done(fut.result())
        elif tasks:
            n = workers or os.cpu_count() or 1
            n = max(1, min(n, len(tasks)))
            if n == 1:
                compiled["step"] = _compile_kernels(study, None, progress)
                for s, f in tasks:
                    done(_task(study, s, f, frames_dir, full))
            else:
                ctx = get_context("spawn")  # numba's threads do not survive fork
                with ProcessPoolExecutor(n, mp_context=ctx, initializer=_init_worker, initargs=((os.cpu_count() or 1) // n,)) as pool:
                    compiled["step"] = _compile_kernels(study, pool, progress)
                    futures = [pool.submit(_task, study, s, f, frames_dir, full) for s, f in tasks]
                    for fut in as_completed(futures):
                        done(fut.result())
        bar.close()
        if tasks:
            # what this run compiled: the compile step's functions, and any the workers still had
            # to compile (a gap in aliasing.study.warmup.UNITS); benchmarks/bench_first_run.py reads it
            write_atomic(out / "compile.json", json.dumps(compiled, indent=1))
        table = _table(out, all_keys)
        return table
    finally:
        fcntl.flock(lock, fcntl.LOCK_UN)
        lock.close()


def _table(out: Path, keys) -> "pandas.DataFrame":
    import pandas as pd

    rows = []
    for key in keys:
        p = out / "cells" / f"{key}.json"
        try:
            row = json.loads(p.read_text())
        except (OSError, json.JSONDecodeError) as e:
            raise ResultsError(f"cell file {str(p)!r} is unreadable ({e}); delete it and re-run to recompute it") from None
        row["cell"] = key
        rows.append(row)
    df = pd.DataFrame(rows)
    for col in df.columns:
        if df[col].dtype == object:
            vals = df[col].map(lambda v: float(v) if v in ("inf", "-inf", "nan") else v)
            if all(isinstance(v, (int, float)) for v in vals):
                df[col] = vals.astype(float)
    write_atomic(out / "results.csv", df.to_csv(index=False))
    with atomic_path(out / "results.parquet") as tmp:
        df.to_parquet(tmp, index=False)
    return df


def load_results(path) -> "pandas.DataFrame":
    """A results table from a results directory (its results.csv) or a CSV file."""
    import pandas as pd

    p = Path(path)
    csv = p / "results.csv" if p.is_dir() else p
    if not csv.is_file():
        raise ResultsError(f"no results table at {str(csv)!r}; run `aliasing study STUDY.toml -o {p}` first")
    return pd.read_csv(csv)
