"""The ranks of a run: MPI through mpi4py when the process was started by ``mpirun``, else one rank.

``world()`` is the run's communicator. A process started without ``mpirun`` (or with one rank)
gets :class:`Serial`, which needs no MPI at all: nothing here imports mpi4py unless a launcher
started the process, so a run without ``mpirun`` behaves exactly as before. A process started
by ``mpirun`` when mpi4py cannot be imported is refused with one line naming the fix (``pip
install .[mpi]``, or ``bash scripts/bootstrap.sh mpi``), before any work.

Everything the run exchanges goes through the few collective calls below, on numpy arrays
and small Python values. The error protocol (``sync``): every rank that meets a failure
between two collective points says so at the next one, and every rank then raises the same
:class:`RankFailure`, so a failure on one rank stops all of them with its message, never a
hang (the command line's backstop, :func:`abort_on_error`, aborts the job on anything else).
"""
from __future__ import annotations

import os
import sys
from typing import Any, Sequence

import numpy as np

from pysph_iad.core.errors import PysphError, RuntimeFailure

#: environment variables a launcher sets in the processes it starts (Open MPI, MPICH/Hydra,
#: PMIx, Slurm's srun with PMI)
LAUNCHER_VARS = ("OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "MPI_LOCALNRANKS",
                 "HYDRA_CONTROL_FD")


class RankFailure(RuntimeFailure):
    """A failure met on one rank, raised on every rank (the message names the rank)."""


def launched_size() -> int:
    """The rank count the launcher announced (1 when no launcher started this process)."""
    for var in ("OMPI_COMM_WORLD_SIZE", "PMI_SIZE"):
        if os.environ.get(var, "").isdigit():
            return int(os.environ[var])
    return 2 if any(v in os.environ for v in LAUNCHER_VARS) else 1


class Serial:
    """One rank, no MPI: every collective is the identity."""

    rank = 0
    size = 1
    mpi = False

    def allreduce(self, value: Any, op: str = "sum") -> Any:
        return value

    def allgather(self, value: Any) -> list[Any]:
        return [value]

    def gather(self, value: Any) -> list[Any] | None:
        return [value]

    def bcast(self, value: Any) -> Any:
        return value

    def scatter(self, values: Sequence[Any]) -> Any:
        return values[0]

    def alltoall(self, values: Sequence[Any]) -> list[Any]:
        return list(values)

    def barrier(self) -> None:
        return None

    def sync(self, error: str = "", payload: Any = None) -> list[Any]:
        if error:
            raise RankFailure(error)
        return [payload]

    def abort(self, code: int = 1) -> None:
        raise SystemExit(code)


class MPIWorld(Serial):
    """COMM_WORLD through mpi4py (the lower-case, pickling calls: numpy arrays go through
    them whole; each rank's messages are a few arrays per exchange)."""

    mpi = True

    def __init__(self, comm: Any) -> None:
        self.comm = comm
        self.rank = int(comm.Get_rank())
        self.size = int(comm.Get_size())
        from mpi4py import MPI
        self._ops = {"sum": MPI.SUM, "min": MPI.MIN, "max": MPI.MAX}

    def allreduce(self, value: Any, op: str = "sum") -> Any:
        if isinstance(value, np.ndarray):
            out = np.empty_like(value)
            self.comm.Allreduce(np.ascontiguousarray(value), out, op=self._ops[op])
            return out
        return self.comm.allreduce(value, op=self._ops[op])

    def allgather(self, value: Any) -> list[Any]:
        return self.comm.allgather(value)

    def gather(self, value: Any) -> list[Any] | None:
        return self.comm.gather(value, root=0)

    def bcast(self, value: Any) -> Any:
        return self.comm.bcast(value, root=0)

    def scatter(self, values: Sequence[Any] | None) -> Any:
        return self.comm.scatter(values, root=0)

    def alltoall(self, values: Sequence[Any]) -> list[Any]:
        return self.comm.alltoall(list(values))

    def barrier(self) -> None:
        self.comm.Barrier()

    def sync(self, error: str = "", payload: Any = None) -> list[Any]:
        """A collective point of the error protocol: every rank's (error, payload); raises
        RankFailure on every rank if any rank brought an error (the lowest rank's message)."""
        got = self.comm.allgather((error, payload))
        bad = [(r, e) for r, (e, _) in enumerate(got) if e]
        if bad:
            r, e = bad[0]
            raise RankFailure(e if e.startswith("rank ") else f"rank {r}: {e}")
        return [p for _, p in got]

    def abort(self, code: int = 1) -> None:
        sys.stdout.flush()
        sys.stderr.flush()
        self.comm.Abort(code)


_WORLD: Serial | None = None


def world() -> Serial:
    """The run's ranks (created once): MPI when a launcher started more than one rank."""
    global _WORLD
    if _WORLD is not None:
        return _WORLD
    size = launched_size()
    if size <= 1:
        _WORLD = Serial()
        return _WORLD
    try:
        from mpi4py import MPI
    except ImportError as exc:
        raise PysphError(
            f"started by mpirun ({size} ranks) but mpi4py cannot be imported ({exc}): install "
            "the MPI extra, `pip install .[mpi]` (mpi4py with Open MPI's wheel), or `bash "
            "scripts/bootstrap.sh mpi`; without mpirun the run needs no MPI") from None
    comm = MPI.COMM_WORLD
    _WORLD = MPIWorld(comm) if comm.Get_size() > 1 else Serial()
    return _WORLD


def abort_on_error(w: Serial, exc: BaseException) -> None:
    """The backstop of a multi-rank run: an exception that escaped the error protocol on one
    rank (a bug, a full disk) is printed with its rank and the whole job is aborted, so the
    other ranks cannot wait for it forever."""
    if w.size > 1:
        import traceback
        tb = "".join(traceback.format_exception(exc)[-6:]) if os.environ.get("PYSPH_IAD_TRACEBACK") else ""
        print(f"{tb}pysph_iad: error on rank {w.rank} of {w.size}: {type(exc).__name__}: {exc}",
              file=sys.stderr, flush=True)
        w.abort(1)
