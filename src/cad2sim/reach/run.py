"""Running a workspace map: chunks on this machine (the compiled kernel spreads each over every
core, the GIL released), or as tasks of a Dask cluster — a local one of worker processes, or an
existing one named by its scheduler's address.  Chunks stream: at most a few are held before
they are merged, so memory stays bounded by the grid whatever the number of samples."""

from __future__ import annotations

import contextlib
import math
import re
import threading
import warnings
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from functools import lru_cache
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from cad2sim.codegen.kernel import CORES
from cad2sim.ground.errors import Cad2SimError, Cad2SimWarning, InputError
from cad2sim.ground.text import inert, shown
from cad2sim.ground.transforms import Array
from cad2sim.mechanism import Mechanism, load
from cad2sim.reach.maps import (
    Partial,
    Settings,
    empty,
    evaluate_chunk,
    merge,
    positional_rank,
    sampling_box,
    words,
)
from cad2sim.reach.result import Workspace, check_grid, finish

SCHEDULER = re.compile(r"(tcp|tls)://[A-Za-z0-9.\-\[\]:]+:\d{1,5}")
MAX_WORKERS = max(8 * CORES, 64)  # local processes: each holds a few files and a model
T = TypeVar("T")
CONNECT_SECONDS = 10  # to reach a scheduler, shake hands, and find a worker
CHUNK = 65536  # samples per chunk: large enough for the kernel's threads, small in memory
MERGE_EVERY = 16  # chunks held before they are merged into the running map
Progress = Callable[[int, int], None]


def workspace(
    mech: Mechanism,
    frame: str,
    samples: int = 1_000_000,
    voxel: float = 0.01,
    orientations: int = 200,
    seed: int = 0,
    *,
    threshold: float = 1e-3,
    chunk: int = CHUNK,
    scheduler: str | None = None,
    workers: int | None = None,
    tls: tuple[Path, Path, Path] | None = None,
    trust: bool = False,
    progress: Progress | None = None,
) -> Workspace:
    """Sample ``samples`` configurations uniformly inside the limits (seeded), and map where
    ``frame`` gets (voxels of ``voxel`` m), with which orientations (``orientations`` bins of
    its z axis), how well (manipulability, inverse condition number) and, with loops, where
    they cannot be assembled or are near a singularity (``threshold``, relative).

    ``scheduler`` (``tcp://host:8786``, ``tls://host:8786`` with ``tls`` = the CA, this
    client's certificate and key files) runs the chunks on that Dask cluster — connecting to a
    scheduler means trusting it, as loading a Python spec does (docs/trust.md) — ``workers``
    on a local cluster of that many processes, its traffic encrypted with credentials made for
    this run alone; otherwise on this process (every core through the
    compiled kernel); its workers load the model from its folder, with ``trust`` as it was
    loaded.  The result is the same for the same seed and settings either way.  ``progress``
    is called with (samples done, samples) after every chunk.

    Raises:
        InputError: an unknown frame, bad settings, a prismatic coordinate without limits.
        Cad2SimError: the cluster cannot be reached or lost a chunk for good.
    """
    if frame not in mech.model.frame:
        raise InputError(f"unknown frame {frame!r}; {mech.name} has {', '.join(mech.frames)}")
    problems = []
    if not (isinstance(samples, int) and samples >= 1):
        problems.append(f"samples must be a whole number >= 1, found {samples!r}")
    if not (voxel > 0 and math.isfinite(voxel)):
        problems.append(f"voxel must be a positive length, found {voxel!r}")
    if not (isinstance(orientations, int) and 1 <= orientations <= 4096):
        problems.append(f"orientations must be 1..4096 bins, found {orientations!r}")
    if not (isinstance(chunk, int) and chunk >= 1):
        problems.append(f"chunk must be >= 1, found {chunk!r}")
    if not (isinstance(seed, int) and 0 <= seed < 2**63):
        problems.append(f"seed must be a whole number >= 0, found {seed!r}")
    if not (math.isfinite(threshold) and 0 < threshold < 1):
        problems.append(f"threshold must be a relative value in (0, 1), found {threshold!r}")
    if workers is not None and not (isinstance(workers, int) and 1 <= workers <= MAX_WORKERS):
        problems.append(
            f"workers must be 1..{MAX_WORKERS} local processes ({CORES} cores here), "
            f"found {workers!r}"
        )
    if scheduler is not None and not SCHEDULER.fullmatch(scheduler):
        problems.append(
            f"scheduler must be a Dask address tcp://HOST:PORT or tls://HOST:PORT, found "
            f"{shown(scheduler)}"
        )
    if problems:
        raise InputError("; ".join(problems))
    lower, upper = sampling_box(mech)
    _check_reach(mech, frame, lower, upper, float(voxel), words(orientations))
    settings = Settings(
        frame,
        samples,
        float(voxel),
        orientations,
        int(seed),
        chunk,
        positional_rank(mech, frame, lower, upper),
        float(threshold),
        tuple(float(v) for v in lower),
        tuple(float(v) for v in upper),
    )
    if tls is not None and not (scheduler or "").startswith("tls://"):
        raise InputError("TLS files are for a tls:// scheduler; give --scheduler tls://HOST:PORT")
    if scheduler is not None or workers is not None:
        partial = _on_dask(mech, settings, scheduler, workers, trust, progress, tls)
    else:
        partial = _here(mech, settings, progress)
    return finish(mech.name, settings, partial, mech.dof)


def _here(mech: Mechanism, settings: Settings, progress: Progress | None) -> Partial:
    with contextlib.suppress(Cad2SimError):  # numpy answers, slower; the Mechanism said why
        mech.compile()
    total = empty(words(settings.orientations))
    held: list[Partial] = []
    done = 0
    # numpy lets go of the GIL in its loops over large arrays, the kernel in C: a chunk per
    # core keeps them all busy; a window of chunks at a time keeps memory bounded
    with ThreadPoolExecutor(max_workers=CORES, thread_name_prefix="cad2sim-map") as pool:
        for start in range(0, settings.chunks, 2 * CORES):
            window = range(start, min(start + 2 * CORES, settings.chunks))
            for part in pool.map(lambda index: evaluate_chunk(mech, settings, index), window):
                held.append(part)
                done += part.samples
                if len(held) >= MERGE_EVERY:
                    total, held = merge([total, *held]), []
                if progress is not None:
                    progress(done, settings.samples)
    return merge([total, *held])


@lru_cache(maxsize=4)
def _worker_mechanism(folder: str, trust: bool) -> Mechanism:
    """The model, loaded and compiled once per worker process."""
    mech = load(folder, trust=trust)
    with contextlib.suppress(Cad2SimError):
        mech.compile()
    return mech


def _chunk_task(folder: str, trust: bool, settings: Settings, index: int) -> Partial:
    """What a Dask worker runs: one chunk of the model in ``folder``."""
    return evaluate_chunk(_worker_mechanism(folder, trust), settings, index)


def _on_dask(
    mech: Mechanism,
    settings: Settings,
    scheduler: str | None,
    workers: int | None,
    trust: bool,
    progress: Progress | None,
    tls: tuple[Path, Path, Path] | None = None,
) -> Partial:
    try:
        from distributed import Client, LocalCluster, as_completed
        from distributed.scheduler import KilledWorker
    except ImportError:
        raise Cad2SimError(
            "Dask is not installed: pip install 'dask[distributed]' (or 'cad2sim[workspace]')"
        ) from None
    folder = mech.model.folder
    if folder is None:
        raise InputError("a Dask run loads the model on its workers: load it from a folder")
    import dask
    from distributed.security import Security

    security = None
    if tls is not None:
        ca, cert, key = (str(p) for p in tls)
        security = Security(
            tls_ca_file=ca, tls_client_cert=cert, tls_client_key=key, require_encryption=True
        )
    cluster = None
    timeouts = {"distributed.comm.timeouts.connect": f"{CONNECT_SECONDS}s"}  # handshake too
    try:
        with dask.config.set(timeouts):
            if scheduler is not None:
                # a scheduler is trusted (docs/trust.md): its answers are unpickled here
                client = _within(
                    lambda: Client(scheduler, timeout=f"{CONNECT_SECONDS}s", security=security),
                    2 * CONNECT_SECONDS,
                )
                client.wait_for_workers(1, timeout=CONNECT_SECONDS)
            else:
                # TLS with credentials made for this run alone: no other local user can send
                # the cluster work (a run_function message) or read its results
                cluster = LocalCluster(
                    n_workers=workers,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    security=True,
                    host="127.0.0.1",
                )
                client = Client(cluster)
    except Exception as error:  # whatever a stranger's server makes the client raise
        said = inert(f"{type(error).__name__}: {error}".strip())[:300]
        raise Cad2SimError(f"cannot use the Dask scheduler {shown(scheduler)}: {said}") from None
    try:
        path = str(Path(folder).resolve())
        in_flight = 4 * max(1, len(client.scheduler_info()["workers"]))
        pending = iter(range(settings.chunks))
        futures = as_completed()
        for index in pending:
            futures.add(client.submit(_chunk_task, path, trust, settings, index, pure=False))
            if futures.count() >= in_flight:
                break
        total = empty(words(settings.orientations))
        held: list[Partial] = []
        done = 0
        for future in futures:
            try:
                part = future.result()
            except KilledWorker as error:
                raise Cad2SimError(
                    f"the Dask cluster lost a chunk for good (its workers died running it: "
                    f"{error}); no map was written"
                ) from None
            held.append(part)
            done += part.samples
            next_index = next(pending, None)
            if next_index is not None:
                futures.add(
                    client.submit(_chunk_task, path, trust, settings, next_index, pure=False)
                )
            if len(held) >= MERGE_EVERY:
                total, held = merge([total, *held]), []
            if progress is not None:
                progress(done, settings.samples)
        return merge([total, *held])
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _within(make: Callable[[], T], seconds: float) -> T:
    """``make()``, or TimeoutError when it has not returned after ``seconds``: Dask's client
    waits for ever on a port that accepts and never shakes hands.  The waiting thread is left
    to the process's end (a daemon)."""
    box: dict[str, Any] = {}

    def run() -> None:
        try:
            box["value"] = make()
        except BaseException as error:  # handed to the caller
            box["error"] = error

    thread = threading.Thread(target=run, name="cad2sim-dask-connect", daemon=True)
    thread.start()
    thread.join(seconds)
    if thread.is_alive():
        raise TimeoutError(f"no handshake within {seconds:g} s (is a Dask scheduler there?)")
    if "error" in box:
        raise box["error"]
    return box["value"]


def _check_reach(
    mech: Mechanism, frame: str, lower: Array, upper: Array, voxel: float, width: int
) -> None:
    """Refuse, before sampling, a voxel so small that the maps over where a pilot sample of the
    frame goes would not fit in memory (:func:`~cad2sim.reach.result.check_grid`)."""
    rng = np.random.default_rng(2718)
    Q = rng.uniform(lower, upper, size=(1000, mech.dof))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", Cad2SimWarning)
        p = mech.fk(Q, frame=frame, on_failure="nan")[:, :3, 3]
    p = p[np.isfinite(p).all(axis=1)]
    if len(p):
        extent = p.max(axis=0) - p.min(axis=0)
        check_grid(tuple(int(v) for v in np.ceil(extent / voxel) + 1), width, voxel)
