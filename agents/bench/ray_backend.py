"""Ray backend of the benchmark (``riser-gym benchmark --backend ray [--address ADDR]``) and the
Ray session shared with ``riser-gym sweep`` (:mod:`agents.studies.sweep`).

Each batch of episodes (:func:`agents.bench.jobs.make_batches`) is one Ray task running the same
:func:`agents.bench.jobs.run_batch` as the process pool, so ``episodes.csv`` is the same, bit for
bit, except the ``wall_s`` column (the episodes are deterministic and the task only moves the
result back). Results come back as they finish; :func:`agents.bench.benchmark.benchmark` appends them
to ``episodes.csv`` at once and keeps its guarantees (Ctrl-C keeps the finished episodes and
prints the resume line; ``--resume`` runs the missing ones, on either backend).

Without an address an embedded local Ray is started for the run (``num_cpus`` = the workers, no
dashboard, worker logs not copied to the terminal, its session files in a folder under the
system temp folder, stopped at the end).

Ray puts the driver's working folder first on every worker's ``sys.path``; a folder holding an
``agents/`` or ``numpy.py`` would then run its code in the workers. Ray is therefore started
from the folder the driver's own packages come from (:func:`code_root`), so the workers import
the driver's code and nothing from the working folder; a task changes into the driver's working
folder before it runs (relative run folders keep working) without putting it on ``sys.path``.
A task whose worker died is retried (:data:`RETRIES` times: the episodes are deterministic);
when the retries run out the run stops with :class:`WorkerLost` (the finished episodes are kept). With an address (``auto``, ``ray://HOST:10001`` or
``HOST:6379``) the tasks run on that cluster: every node needs riser-gym installed (the same
version), as the driver's ``riser_gym``/``agents``/``baselines`` modules are not shipped.

Ray is an optional extra: ``pip install -e ".[ray]"`` (here: with ``-c constraints-cpu.txt``).
"""

from __future__ import annotations

import os
import signal
import sys
import tempfile
from contextlib import contextmanager, nullcontext
from pathlib import Path

from riser_gym.errors import require_extra
from riser_gym.pool import sigint_deferred


def require_ray():
    """The ``ray`` module, or :class:`riser_gym.errors.MissingExtra` naming the ``[ray]`` extra."""
    return require_extra("ray", "ray", "--backend ray")


#: how often a task whose worker process died (killed, out of memory) is run again
RETRIES = 3
#: the driver's working folder, passed to the workers of a local Ray (they start elsewhere)
CWD_VAR = "RISER_GYM_RAY_CWD"


class WorkerLost(RuntimeError):
    """A Ray worker died while it ran a task, :data:`RETRIES` + 1 times."""


def code_root() -> Path:
    """The folder the driver imports ``agents`` (and ``riser_gym``, ``baselines``) from: the one
    Ray is started from, so that the path Ray gives the workers is a folder of trusted code."""
    return Path(__file__).resolve().parents[2]


@contextmanager
def _started_from(folder: Path):
    """Run the block with ``folder`` as the working folder (Ray records the driver's working folder
    as the workers' first ``sys.path`` entry, and its processes inherit it); the driver's own
    working folder is back afterwards and named to the workers in ``$RISER_GYM_RAY_CWD``."""
    here = os.getcwd()
    old = os.environ.get(CWD_VAR)
    os.environ[CWD_VAR] = here
    os.chdir(folder)
    try:
        yield
    finally:
        os.chdir(here)
        if old is None:
            os.environ.pop(CWD_VAR, None)
        else:
            os.environ[CWD_VAR] = old


def temp_dir() -> Path:
    """Where a local Ray keeps its session files: ``<system temp>/riser-gym-ray-<uid>`` (short:
    Ray's socket paths must stay under 107 characters)."""
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    return Path(tempfile.gettempdir()) / f"riser-gym-ray-{uid}"


#: run by the watchdog (``python -I``: nothing from the working folder): it reads the session ids
#: of the local Ray's processes from stdin; at EOF without ``done`` (the driver died, even by
#: SIGKILL) it SIGKILLs every process of those sessions (Ray's agents and workers included)
_WATCHDOG = """
import os, signal, sys
sids = set()
for line in sys.stdin:
    if line.strip() == "done":
        sys.exit(0)
    sids.add(int(line))
for pid in os.listdir("/proc"):
    try:
        with open(f"/proc/{pid}/stat") as f:
            sid = int(f.read().rsplit(")", 1)[1].split()[3])
        if sid in sids:
            os.kill(int(pid), signal.SIGKILL)
    except (OSError, ValueError, IndexError):
        pass
"""


def _start_watchdog():
    """The watchdog process (its own session, SIGINT-proof), or None where there is no /proc."""
    import subprocess

    if not os.path.isdir("/proc"):
        return None
    try:
        return subprocess.Popen(
            [sys.executable, "-I", "-c", _WATCHDOG],
            stdin=subprocess.PIPE,
            text=True,
            start_new_session=True,
            cwd=code_root(),
        )
    except OSError:
        return None


def _tell(watchdog, line: str) -> None:
    if watchdog is not None and watchdog.stdin and not watchdog.stdin.closed:
        try:
            watchdog.stdin.write(line + "\n")
            watchdog.stdin.flush()
        except (OSError, ValueError):
            pass


@contextmanager
def _own_session(groups: list, watchdog=None):
    """While a local Ray starts: its processes (GCS, raylet, and through the raylet its agents
    and workers) get a session of their own, so a Ctrl-C in the terminal (SIGINT to the
    foreground process group) reaches the driver only; they still die with the driver (Ray's
    fate-sharing, and the ``watchdog`` that is told each session at once). Their process group
    ids (= session ids) are appended to ``groups``. Ray's private ``ConsolePopen`` is patched for
    the block; without it, nothing."""
    try:
        from ray._private import services
    except ImportError:
        yield
        return
    base = getattr(services, "ConsolePopen", None)
    if base is None or sys.platform == "win32":
        yield
        return

    class Popen(base):
        def __init__(self, *args, **kwargs):
            kwargs.setdefault("start_new_session", True)
            super().__init__(*args, **kwargs)
            groups.append(self.pid)
            _tell(watchdog, str(self.pid))

    services.ConsolePopen = Popen
    try:
        yield
    finally:
        services.ConsolePopen = base


@contextmanager
def ray_session(workers: int | None = None, address: str | None = None):
    """Connect to the cluster at ``address``, or start an embedded local Ray with ``workers``
    CPUs; yields the ``ray`` module and shuts Ray down on exit (also after Ctrl-C or an error).
    An already initialised Ray (e.g. by the caller) is used as it is and left running."""
    ray = require_ray()
    if ray.is_initialized():
        yield ray
        return
    kw = dict(include_dashboard=False, log_to_driver=False, configure_logging=True, logging_level="warning")
    if address:
        kw["address"] = address
    else:  # "local": a new local instance, even where RAY_ADDRESS names a cluster
        d = temp_dir()
        d.mkdir(parents=True, exist_ok=True)
        kw.update(address="local", num_cpus=int(workers or 1), _temp_dir=str(d))
    os.environ.setdefault("RAY_DEDUP_LOGS", "0")
    groups: list = []  # the process groups of the local Ray's processes
    watchdog = None if address else _start_watchdog()
    try:
        with (
            sigint_deferred(block=True),
            nullcontext() if address else _own_session(groups, watchdog),
            _started_from(code_root()),
        ):
            try:
                ray.init(**kw)
            except (ConnectionError, RuntimeError) as e:
                raise ValueError(
                    f"Ray could not start or connect (address={address or 'local'}): "
                    f"{str(e).splitlines()[0] if str(e) else type(e).__name__}"
                ) from None
        yield ray
    finally:  # also after a Ctrl-C held back during ray.init
        with sigint_deferred():
            if ray.is_initialized():
                ray.shutdown()
            _kill_groups(groups)
            if watchdog is not None:
                _tell(watchdog, "done")
                watchdog.stdin.close()
                watchdog.wait()


def _kill_groups(groups: list) -> None:
    """SIGKILL what is left of the local Ray's process groups after ``ray.shutdown()`` (an agent
    the raylet was still starting when the run stopped)."""
    for pgid in groups:
        try:
            os.killpg(pgid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass


def _task(batch):
    """One batch of episodes in a Ray worker: the benchmark's ``run_batch`` (SIGINT ignored: the
    driver stops the run)."""
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the worker's main thread
        pass
    cwd = os.environ.get(CWD_VAR)
    if cwd and os.path.isdir(cwd):  # relative run folders as the driver sees them; not on sys.path
        os.chdir(cwd)
    from agents.bench.jobs import run_batch

    return run_batch(batch)


def run_jobs_ray(jobs, workers: int, address: str | None = None):
    """Yield ``(job, metrics, trajectory or None)`` as the Ray tasks finish (any order), at most
    ``workers`` in flight. ``jobs``: batches (lists of jobs, one task each) or single jobs (a
    batch of one each). Closing the generator (Ctrl-C, an error) cancels the rest and shuts
    Ray down."""
    jobs = [list(j) if isinstance(j, (list, tuple)) else [j] for j in jobs]
    if not jobs:
        return
    with ray_session(workers, address) as ray:
        remote = ray.remote(num_cpus=1, max_retries=RETRIES)(_task)  # a dead worker's task again
        queue = list(reversed(jobs))
        pending: dict = {}
        ok = False
        try:
            while queue or pending:
                while queue and len(pending) < max(1, workers):
                    job = queue.pop()
                    pending[remote.remote(job)] = job
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    job = pending.pop(ref)
                    try:
                        results = ray.get(ref)
                    except ray.exceptions.RayTaskError as e:  # the task's own exception, re-raised here
                        cause = e.as_instanceof_cause()
                        raise cause from None
                    except ray.exceptions.RayError as e:  # the worker or its node died, RETRIES + 1 times
                        raise WorkerLost(
                            f"a Ray worker died {RETRIES + 1} times running the same task ({type(e).__name__})"
                        ) from None
                    yield from results
            ok = True
        finally:
            if not ok:
                with sigint_deferred():
                    for ref in pending:
                        try:
                            ray.cancel(ref, force=True)
                        except Exception:  # noqa: BLE001 (already finished or gone)
                            pass
