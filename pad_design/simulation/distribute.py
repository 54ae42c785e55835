"""Chunks of a batch, and the chunks on a Dask cluster: :func:`chunks`, :func:`map_chunks`.

Maps and tolerance studies cut their members into chunks (:func:`chunks`) and run
each chunk as one compiled batch. Members never interact (each has its own state,
drive and motor in the batch), so a member's result does not depend on which chunk
it ran in, nor on which machine: the local run and a run on a ``dask.distributed``
cluster are equal to the bit (tests/test_distribute.py runs a two-worker
``LocalCluster``). Without a scheduler nothing of Dask is imported; with one,
``dask[distributed]`` is needed (the ``distributed`` extra).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import Any

from pad_design.errors import InputError

__all__ = ["DEFAULT_CHUNK", "chunks", "client_for", "map_chunks"]

#: how many members a chunk holds, so that the compiled batch's memory (its recorded
#: channels) stays in tens of MB and a cluster gets enough tasks to share out
DEFAULT_CHUNK = 2048


def chunks(items: Sequence, size: int = DEFAULT_CHUNK) -> list[Sequence]:
    """``items`` cut in order into consecutive pieces of at most ``size``."""
    if not (isinstance(size, int) and size >= 1):
        raise InputError(f"chunk size {size!r}: it must be a whole number ≥ 1")
    return [items[i : i + size] for i in range(0, len(items), size)]


def client_for(scheduler: Any):
    """A ``distributed.Client`` for ``scheduler``: an address (``tcp://host:8786``), a
    ``LocalCluster`` or a ``Client`` (returned as it is)."""
    try:
        from distributed import Client
    except ImportError:
        raise InputError(
            "--scheduler needs dask.distributed: pip install 'pad-design[distributed]'"
        ) from None
    if isinstance(scheduler, Client):
        return scheduler
    if isinstance(scheduler, str) and not scheduler.strip():
        raise InputError("scheduler address is empty; give e.g. tcp://127.0.0.1:8786")
    try:
        return Client(scheduler, timeout="10s")
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        raise InputError(
            f"scheduler {scheduler!r}: could not connect ({exc}); start one with "
            "`dask scheduler` and workers with `dask worker ADDRESS`"
        ) from None


def map_chunks(
    fn: Callable[..., Any],
    pieces: Iterable[Any],
    *,
    scheduler: Any,
    progress: Callable[[int], None] | None = None,
) -> list[Any]:
    """``[fn(piece) for piece in pieces]`` on the cluster at ``scheduler``, each piece a
    Dask task (``fn`` and the pieces are pickled to the workers; the workers need
    pad-design installed).

    Results come back in the order of ``pieces``. ``progress(i)`` is called with the
    number of pieces done as each one finishes. (Here, the callers run their chunks in
    turn themselves, with progress within each chunk.)
    """
    pieces = list(pieces)
    from distributed import as_completed

    client = client_for(scheduler)
    try:
        futures = client.map(fn, pieces, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        out: list[Any] = [None] * len(pieces)
        for done, future in enumerate(as_completed(futures), start=1):
            out[index[future.key]] = future.result()
            if progress is not None:
                progress(done)
        return out
    finally:
        if client is not scheduler:
            client.close()
