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
import threading
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import popen_spawn_posix, spawn
from multiprocessing.context import SpawnContext, SpawnProcess
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from aliasing import limits
from aliasing.atomic import atomic_path, stale_temporaries, write_atomic

if TYPE_CHECKING:
    import pandas

from aliasing.errors import AliasingError, ResultsError, SchedulerError, StudyError
from aliasing.jit import compile_log
from aliasing.study.cells import cell_key, run_scenario, with_fingerprints

__all__ = ["run_study", "write_atomic", "load_results", "ResultsError", "estimate_seconds", "check_study_size", "read_cell",
           "NUMERIC_COLUMNS"]

#: Columns of a results table that hold numbers (metrics, their inputs, timings, storage).
NUMERIC_COLUMNS = ("aliasing_error", "moire", "blur", "blur_magnified", "rmse", "psnr", "ssim", "delta_e", "flip", "flicker", "uv_error", "mean_lod",
                   "texels_per_pixel", "storage_bytes", "storage_ratio", "time_raster_s", "time_shade_s", "time_reference_s",
                   "time_frame_s", "pixels", "undersampled_px", "resolvable_px", "temporal_frames", "covered_px", "edge_px",
                   "texture_width", "texture_height", "reference_fallback_px", "reference_error_bound", "reference_edge_px")


def _prepare(out: Path):
    try:
        (out / "cells").mkdir(parents=True, exist_ok=True)
        probe = out / ".write-test"
        probe.write_text("ok")
        probe.unlink()
        probe = out / "cells" / ".write-test"  # a read-only cells/ would lose every computed cell
        probe.write_text("ok")
        probe.unlink()
    except OSError as e:
        raise ResultsError(f"results directory {str(out)!r} is not writable ({e.strerror}: {e.filename}); choose another -o/--output") from None
    try:
        lock = open(out / ".lock", "w")
    except OSError as e:
        raise ResultsError(f"results directory {str(out)!r}: cannot open its .lock ({e.strerror}); choose another -o/--output") from None
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        lock.close()
        raise ResultsError(f"results directory {str(out)!r} is in use by another study (its .lock is held); wait or use another -o") from None
    # what a killed run left half-written (atomic_path's temporaries): no writer is alive now
    for folder in (out, out / "cells", out / "frames"):
        stale_temporaries(folder)
    return lock


def _study_json(study) -> str:
    """The study as run: its settings, the fingerprint of each method's code (`aliasing.fingerprint`),
    the libraries' versions and every plug-in (module, file, SHA-256, distribution)."""
    from aliasing.sources import library_versions
    from aliasing.plugins import plugin_records

    d = dataclasses.asdict(dataclasses.replace(study, fingerprints={}, plugins=()))
    d.pop("fingerprints")
    d["filters"] = [{"name": f.name, "label": f.label, "options": dataclasses.asdict(f.options)} for f in study.filters]
    d["fingerprints"] = {name: fp.record() for name, fp in study.fingerprints.items()}
    d["libraries"] = library_versions()
    d["plugins"] = plugin_records()
    return json.dumps(d, indent=2, sort_keys=True, default=float)


def _task(study, scenario, filters, frames_dir, full=False, keys=None, payload=None):
    """What a worker runs: one scenario's missing cells, stored under ``keys`` (made by the main
    process: a key names the code the main process fingerprinted). Returns ([(key, row)], what the
    worker still compiled before its first cell: empty when the compile step covered everything)."""
    from aliasing.study.warmup import ensure_warm

    if payload is not None:  # a Dask worker: the plug-in filters of the main process, once per process
        from aliasing.plugins import install_payload

        install_payload(payload)
    if keys is not None:  # the keys name the main process's code: this process must run the same
        _same_code(study, [f.name for f in filters])
    late = ensure_warm(study)
    rows = run_scenario(study, scenario, filters, frames_dir=frames_dir, full=full)
    keys = keys or [cell_key(study, scenario, f) for f in filters]
    return list(zip(keys, rows, strict=True)), late


_CHECKED_CODE: set = set()


def _same_code(study, names) -> None:
    """Refuse, in a worker, to compute cells whose key names code other than this process's (a
    Dask worker with another copy of the package, other library versions, another GL driver, or a
    file edited since the main process started): its numbers would be cached under the wrong
    fingerprint. Checked once per process and method."""
    from aliasing.errors import SchedulerError
    from aliasing.fingerprint import method_fingerprint

    for name in dict.fromkeys(list(names) + ["reference"]):
        want = study.fingerprints.get(name)
        if want is None or (name, want.digest) in _CHECKED_CODE:
            continue
        have = method_fingerprint(name)
        by_value = any(k.startswith("<") and k.endswith(f":{name}>") for k in want.files)  # a script's filter: sent as it is
        if have.common_digest != want.common_digest or have.libraries != want.libraries or (
                not by_value and have.method_digest != want.method_digest):
            differ = sorted(k for k in set(want.files) | set(have.files) if want.files.get(k) != have.files.get(k))
            libs = sorted(k for k in want.libraries if want.libraries[k] != have.libraries.get(k))
            raise SchedulerError(f"a worker process ({os.uname().nodename}, pid {os.getpid()}) runs other code for {name!r} than the "
                                 f"study's main process: {', '.join(differ[:6] + [f'library {k}' for k in libs]) or 'see its files'}"
                                 f"{' ...' if len(differ) > 6 else ''}; give every worker the same checkout and libraries")
        _CHECKED_CODE.add((name, want.digest))


def _watch_parent(parent: int, period: float = 0.5):
    """Exit this worker as soon as the study's main process is gone (SIGKILL leaves no chance to
    stop the pool): the worker is re-parented, so its parent pid changes."""
    while True:
        time.sleep(period)
        if os.getppid() != parent:
            os._exit(3)


def _init_worker(threads: int, parent: int | None = None, payload: bytes | None = None):
    import numba

    numba.set_num_threads(max(1, threads))
    if payload is not None:  # the main process's plug-in filters (files, modules, a script's by value)
        from aliasing.plugins import install_payload

        install_payload(payload)
    if parent is not None:
        threading.Thread(target=_watch_parent, args=(parent,), daemon=True, name="aliasing-parent-watch").start()


class _NoMainPopen(popen_spawn_posix.Popen):
    """A spawned worker that does not run the calling program's ``__main__`` again: the workers
    get their plug-in filters from `aliasing.plugins.worker_payload`, so a script without an
    ``if __name__ == "__main__"`` guard, ``python -`` and a notebook all work."""

    _lock = threading.Lock()

    def _launch(self, process_obj):
        real = spawn.get_preparation_data
        me = threading.get_ident()

        def without_main(name):
            data = real(name)
            if threading.get_ident() == me:  # only this launch: another thread's spawn keeps its __main__
                data.pop("init_main_from_path", None)
                data.pop("init_main_from_name", None)
            return data

        with self._lock:
            spawn.get_preparation_data = without_main
            try:
                super()._launch(process_obj)
            finally:
                spawn.get_preparation_data = real


class _NoMainProcess(SpawnProcess):
    @staticmethod
    def _Popen(process_obj):
        return _NoMainPopen(process_obj)


class _NoMainContext(SpawnContext):
    Process = _NoMainProcess


def estimate_seconds(study, n_cells: int, workers: int) -> float:
    """A rough wall time for ``n_cells`` cells of ``study`` on ``workers`` processes: per cell a
    fixed cost plus the shading passes over its pixels (the repeats, the flicker frames and the
    reference), measured at about 2e-7 s per pixel and pass on one core of the CI machine."""
    res = max(study.axes.get("resolution", [128]))
    passes = (study.repeats + 2) * (study.flicker_frames if "flicker" in study.metrics else 1) + 2
    per_cell = 0.02 + res * res * 2e-7 * passes
    return n_cells * per_cell / max(1, workers)


def _plural(n: int, word: str) -> str:
    return f"{n:,} {word}{'' if n == 1 else 's'}"


def _estimate(s: float) -> str:
    return "under 1 s" if s < 1 else f"about {_duration(s)}"


def _duration(s: float) -> str:
    if s < 90:
        return f"{s:.0f} s"
    if s < 5400:
        return f"{s / 60:.0f} min"
    if s < 172800:
        return f"{s / 3600:.1f} h"
    return f"{s / 86400:.0f} days"


def _processes(n: int) -> str:
    return f" on {n} process" if n == 1 else f" on {n} processes"


def check_study_size(study, yes: bool = False) -> None:
    """Refuse a study with more cells than `limits.STUDY_CELL_LIMIT` unless ``yes``, and any past
    `limits.STUDY_HARD_LIMIT` (its scenario list alone would not fit in memory)."""
    n = study.n_cells
    what = f"{_plural(study.n_scenarios, 'scenario')} x {_plural(len(study.filters), 'filter')} = {_plural(n, 'cell')}"
    if n > limits.STUDY_HARD_LIMIT:
        raise StudyError(f"study {study.name}: {what}, more than the {limits.STUDY_HARD_LIMIT:,} a study may hold; "
                         f"use fewer axis values or split it into several studies")
    if n > limits.STUDY_CELL_LIMIT and not yes:
        raise StudyError(f"study {study.name}: {what} (about {_duration(estimate_seconds(study, n, os.cpu_count() or 1))}), "
                         f"more than {limits.STUDY_CELL_LIMIT:,}; give --yes to run it anyway, or use fewer axis values")


def read_cell(path: Path, study=None):
    """A cell file's row, or (None, why) when it is unreadable or not a cell of this study: not a
    JSON object, no filter or method, or a metric that is neither a number nor nan/inf."""
    try:
        row = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        return None, f"unreadable ({e})"
    if not isinstance(row, dict):
        return None, f"not a JSON object (a {type(row).__name__})"
    for key in ("filter", "method"):
        if not isinstance(row.get(key), str):
            return None, f"has no {key}"
    wanted = list(study.metrics) if study is not None else []
    wanted = [m for m in wanted if m != "flicker" or "flicker" in row] + ["time_shade_s", "pixels"]
    for m in wanted:
        v = row.get(m)
        if isinstance(v, bool) or not (isinstance(v, (int, float)) or v in ("nan", "inf", "-inf")):
            return None, f"has {m} = {v!r}, not a number"
    for m in NUMERIC_COLUMNS:
        v = row.get(m, 0.0)
        if isinstance(v, bool) or not (isinstance(v, (int, float)) or v in ("nan", "inf", "-inf")):
            return None, f"has {m} = {v!r}, not a number"
    return row, ""


def check_peer_wraps(study) -> None:
    """Every peer method of ``study`` against every texture of its texture axis: a wrap mode the
    peer cannot reproduce (`aliasing.peers.base.check_peer_wrap`) is a FilterError naming the
    peer and the texture before any work, not a failure when that scenario's cell runs. Reads the
    textures' tables (wrap, border), never their texels."""
    from types import SimpleNamespace

    from aliasing.methods import parse_method
    from aliasing.peers.base import check_peer_wrap
    from aliasing.study.spec import CHECKER, texture_table

    peers = [m for m in (parse_method(f.name) for f in study.filters) if m.kind == "peer"]
    for tname in dict.fromkeys(study.axes.get("texture", [CHECKER])) if peers else ():
        table = {} if tname == CHECKER else texture_table(study, tname)  # (the axes' checker: the default wrap, repeat)
        border = np.atleast_1d(np.asarray(table.get("border", 0.0), dtype=np.float64))
        tex = SimpleNamespace(wrap=table.get("wrap", "repeat"), border_linear=border)
        for m in peers:
            check_peer_wrap(m.family, tex, m.name, tname)


def _check_scheduler(address: str, timeout: float = 5.0) -> None:
    """Fail fast, with the address, when nothing listens at a tcp:// scheduler address."""
    import socket
    from urllib.parse import urlsplit

    if not address.startswith(("tcp://", "tls://")):
        return
    try:
        parts = urlsplit(address)
        host, port = parts.hostname, parts.port
    except ValueError:
        host = port = None
    if not host or not port:
        raise SchedulerError(f"--scheduler {address!r} needs a host and a port, like tcp://127.0.0.1:8786")
    try:
        socket.create_connection((host, port), timeout=timeout).close()
    except OSError as e:
        raise SchedulerError(f"--scheduler {address}: no Dask scheduler answers there ({e.strerror or e}); start one with "
                             f"`dask scheduler` or check the address") from None


def _compile_kernels(study, pool, progress: bool) -> list[str]:
    """Compile the study's kernels before any cell runs (`aliasing.study.warmup`): what all
    methods share in this process, then the methods' groups on the pool's processes (two cores
    compile at once), each kernel once. On later runs this only loads numba's cache (a second or
    two). Returns the names of the functions compiled, one entry per compile."""
    from tqdm import tqdm

    from aliasing.study import warmup

    units = warmup.units_for(study)
    log = compile_log()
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
              full: bool = False, yes: bool = False) -> "pandas.DataFrame":
    """Run the study's missing cells into ``out`` and return the full results table.

    ``workers``: local processes (default: all cores); ``scheduler``: a Dask scheduler address
    (``tcp://HOST:PORT``) to run the scenarios on that cluster instead; ``full``: force every
    effect on instead of following the plan (for the planner's benchmark). Before anything runs
    it prints the scenario and cell counts and an estimated time, and refuses a study past
    `limits.STUDY_CELL_LIMIT` cells unless ``yes`` (`check_study_size`).
    """
    from tqdm import tqdm

    from aliasing.methods import require_method

    for f in study.filters:  # a peer whose extra is missing fails here, before any work, in one line
        require_method(f.name)
    check_peer_wraps(study)
    check_study_size(study, yes)
    study = with_fingerprints(study)  # the code as it is now names every cell of this run
    n_local = workers or os.cpu_count() or 1
    payload = None
    if scheduler or n_local > 1:  # what the workers need to register this process's plug-in filters (refused here, in one line)
        from aliasing.plugins import worker_payload

        try:
            payload = worker_payload()
        except AliasingError:
            if scheduler or study.n_scenarios > 1:
                raise
            # one scenario runs in this process whatever the workers: nothing needs sending
    if scheduler:
        _check_scheduler(scheduler)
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
        for scenario in study.iter_scenarios():
            missing, missing_keys = [], []
            for f in study.filters:
                key = cell_key(study, scenario, f)
                all_keys.append(key)
                path = out / "cells" / f"{key}.json"
                if path.exists():
                    row, why = read_cell(path, study)
                    if row is not None:
                        continue
                    print(f"study {study.name}: cell file {path} {why}: computing it again", file=sys.stderr)
                    try:
                        path.unlink()
                    except OSError:
                        pass
                missing.append(f)
                missing_keys.append(key)
            if missing:
                tasks.append((scenario, missing, missing_keys))
        n_cells = sum(len(m) for _, m, _ in tasks)
        n_workers = 1 if scheduler is None and (workers or os.cpu_count() or 1) == 1 else (workers or os.cpu_count() or 1)
        print(f"study {study.name}: {_plural(study.n_scenarios, 'scenario')} x {_plural(len(study.filters), 'filter')} = "
              f"{_plural(study.n_cells, 'cell')}, "
              f"{n_cells:,} to compute ({_estimate(estimate_seconds(study, n_cells, n_workers))}"
              f"{'' if scheduler else _processes(min(n_workers, max(1, len(tasks))))})", file=sys.stderr)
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

            try:
                client = Client(scheduler, timeout="10s")
            except (OSError, TimeoutError) as e:
                raise SchedulerError(f"--scheduler {scheduler}: cannot connect ({e}); check that a Dask scheduler runs there") from None
            with client:
                sent = client.scatter(payload, broadcast=True)  # once to every worker, not with every task
                futures = [client.submit(_task, study, s, f, frames_dir, full, k, sent, pure=False) for s, f, k in tasks]
                for fut in dask_completed(futures):
                    done(fut.result())
        elif tasks:
            n = workers or os.cpu_count() or 1
            n = max(1, min(n, len(tasks)))
            if n == 1:
                compiled["step"] = _compile_kernels(study, None, progress)
                for s, f, k in tasks:
                    done(_task(study, s, f, frames_dir, full, k))
            else:
                ctx = _NoMainContext()  # spawned (numba's threads do not survive fork), without re-running __main__
                with ProcessPoolExecutor(n, mp_context=ctx, initializer=_init_worker,
                                         initargs=((os.cpu_count() or 1) // n, os.getpid(), payload)) as pool:
                    compiled["step"] = _compile_kernels(study, pool, progress)
                    futures = [pool.submit(_task, study, s, f, frames_dir, full, k) for s, f, k in tasks]
                    for fut in as_completed(futures):
                        done(fut.result())
        bar.close()
        if tasks:
            # what this run compiled: the compile step's functions, and any the workers still had
            # to compile (a gap in warmup.units_for); benchmarks/bench_first_run.py reads it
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
        row, why = read_cell(p)
        if row is None:
            raise ResultsError(f"cell file {str(p)!r} {why}; delete it and re-run to recompute it")
        row["cell"] = key
        rows.append(row)
    df = pd.DataFrame(rows)
    for col in df.columns:
        if not pd.api.types.is_numeric_dtype(df[col]):
            vals = df[col].map(lambda v: float(v) if v in ("inf", "-inf", "nan") else v)
            if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
                df[col] = vals.astype(float)
            elif col in NUMERIC_COLUMNS:  # read_cell refused these; never let CSV and parquet disagree
                raise ResultsError(f"column {col} of the cells in {str(out / 'cells')!r} holds non-numbers; delete those cells and re-run")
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
    try:
        df = pd.read_csv(csv)
    except pd.errors.EmptyDataError:
        raise ResultsError(f"results table {str(csv)!r} is empty (no header, no rows); re-run the study that wrote it") from None
    except (pd.errors.ParserError, UnicodeDecodeError, OSError, ValueError) as e:
        raise ResultsError(f"results table {str(csv)!r} is not a readable CSV ({str(e).splitlines()[0]}); re-run the study "
                           f"or restore the file") from None
    for col in ("filter", "method"):
        if col not in df.columns:
            raise ResultsError(f"results table {str(csv)!r} has no {col!r} column; it is not a study's results.csv")
    for col in NUMERIC_COLUMNS:
        if col in df.columns and not pd.api.types.is_numeric_dtype(df[col]):
            num = pd.to_numeric(df[col], errors="coerce")
            bad = df[col][num.isna() & df[col].notna() & ~df[col].astype(str).str.lower().isin(["nan", "inf", "-inf"])]
            if len(bad):
                raise ResultsError(f"results table {str(csv)!r}: column {col} holds {bad.iloc[0]!r} (row {bad.index[0] + 1}), "
                                   f"not a number; fix the file or re-run the study")
            df[col] = num
    return df
