"""Running a workspace map: chunks on this machine (the compiled kernel spreads each over every
core, the GIL released), or as tasks of a Dask cluster — a local one of worker processes, or an
existing one named by its scheduler's address.  Chunks stream: at most a few are held before
they are merged, so memory stays bounded by the grid whatever the number of samples."""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from functools import lru_cache
from pathlib import Path

from cad2sim.codegen.kernel import CORES
from cad2sim.ground.errors import Cad2SimError, InputError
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
from cad2sim.reach.result import Workspace, finish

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
    trust: bool = False,
    progress: Progress | None = None,
) -> Workspace:
    """Sample ``samples`` configurations uniformly inside the limits (seeded), and map where
    ``frame`` gets (voxels of ``voxel`` m), with which orientations (``orientations`` bins of
    its z axis), how well (manipulability, inverse condition number) and, with loops, where
    they cannot be assembled or are near a singularity (``threshold``, relative).

    ``scheduler`` (``tcp://host:8786``) runs the chunks on that Dask cluster, ``workers`` on a
    local cluster of that many processes; otherwise on this process (every core through the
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
    if problems:
        raise InputError("; ".join(problems))
    lower, upper = sampling_box(mech)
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
    if scheduler is not None or workers is not None:
        partial = _on_dask(mech, settings, scheduler, workers, trust, progress)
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
    cluster = None
    try:
        if scheduler is not None:
            client = Client(scheduler, timeout="10s")
        else:
            cluster = LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
            )
            client = Client(cluster)
    except OSError as error:
        raise Cad2SimError(f"cannot reach the Dask scheduler {scheduler}: {error}") from None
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
