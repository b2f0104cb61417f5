"""Independent jobs on local processes or on a Ray cluster, with results in job order.

A job's result depends only on its arguments (seeds included), so every backend gives the same
results (docs/method.md). ``local`` runs them in this process (``workers == 1``) or on
``forkserver`` processes (``fork`` is unsafe once torch or numba threads exist); ``ray`` as
``ray.remote`` tasks on a local Ray or a cluster whose nodes share the jobs' files
(docs/cluster.md). :func:`ray_session` is the one place Ray is started: a Ray started there
is shut down at its end; one already initialized is reused and left running.
"""

from __future__ import annotations

import multiprocessing
import os
import re
import socket
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from typing import Any

from bot_env.validation import ConfigError, fail

BACKENDS = ("local", "ray")
#: how long (s) a ``HOST:PORT`` Ray address gets to accept a TCP connection before it is taken
#: for unreachable (Ray's own client retries for about 35 s before it gives up)
PROBE_TIMEOUT_S = 5.0
#: a Ray address that names a host and a port: ``HOST:PORT`` or ``ray://HOST:PORT``
_HOST_PORT = re.compile(r"(?:ray://)?(?P<host>\[[^\]]+\]|[^:/\[\]]+):(?P<port>[0-9]+)/?")


def default_workers() -> int:
    """The number of CPUs this process may use (at least 1)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not on Linux
        return max(1, os.cpu_count() or 1)


def check_backend(backend: str, workers: int) -> None:
    """Validate ``backend`` and ``workers`` (raises :class:`ConfigError`)."""
    if backend not in BACKENDS:
        raise fail("backend", backend, f"one of {list(BACKENDS)}")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise fail("workers", workers, "an integer >= 1")
    if backend == "ray":
        try:
            import ray  # noqa: F401
        except ImportError as err:
            raise ConfigError(
                "backend: got 'ray' but Ray is not installed; allowed: 'local', or install "
                "the optional extra with `pip install bot_env[ray]`"
            ) from err


def run_jobs(
    fn: Callable[..., Any],
    jobs: Sequence[tuple],
    *,
    workers: int = 1,
    backend: str = "local",
    ray_address: str | None = None,
    progress: bool = False,
    desc: str = "jobs",
    on_result: Callable[[int, Any], None] | None = None,
) -> list[Any]:
    """``[fn(*job) for job in jobs]``, possibly in parallel, in the order of ``jobs``.

    Parameters
    ----------
    fn : callable
        A module-level function (it is pickled by name for the worker processes).
    jobs : sequence of tuple
        The arguments of each call.
    workers : int
        Processes (local) or CPUs of a local Ray (ignored when joining a cluster).
    backend : {"local", "ray"}
    ray_address : str, optional
        Address of an existing Ray cluster (``"auto"``, ``"ray://host:port"``).
    progress : bool
        Show a tqdm bar (labelled ``desc``) over finished jobs.
    desc : str
    on_result : callable, optional
        Called as ``on_result(i, result)`` in this process as each job finishes.
    """
    check_backend(backend, workers)
    jobs = list(jobs)
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(jobs), desc=desc, unit="job")
    results: list[Any] = [None] * len(jobs)

    def done(i: int, result: Any) -> None:
        results[i] = result
        if on_result is not None:
            on_result(i, result)
        if bar is not None:
            bar.update(1)

    try:
        if backend == "ray":
            _run_ray(fn, jobs, workers, ray_address, done)
        elif workers == 1 or len(jobs) <= 1:
            for i, job in enumerate(jobs):
                done(i, fn(*job))
        else:
            _run_processes(fn, jobs, workers, done)
    finally:
        if bar is not None:
            bar.close()
    return results


def _run_processes(
    fn: Callable[..., Any], jobs: list[tuple], workers: int, done: Callable[[int, Any], None]
) -> None:
    """The jobs on a pool of ``forkserver`` processes, ``done(i, result)`` as each finishes."""
    context = multiprocessing.get_context("forkserver")
    n = min(workers, len(jobs))
    pool = ProcessPoolExecutor(max_workers=n, mp_context=context)
    try:
        futures = {pool.submit(fn, *job): i for i, job in enumerate(jobs)}
        for fut in as_completed(futures):
            done(futures[fut], fut.result())
    except BaseException:
        # fail fast: do not run the queued jobs whose results would be thrown away
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


@contextmanager
def ray_session(workers: int, address: str | None = None) -> Iterator[None]:
    """Ray for the jobs of the ``with`` block: joined, started, or the running one reused.

    Parameters
    ----------
    workers : int
        CPUs of a local Ray started here (``address`` None); ignored when joining a cluster.
    address : str, optional
        A running cluster to join (``"HOST:PORT"`` of its head, ``"auto"``, ``"ray://..."``).

    Raises
    ------
    ConfigError
        No cluster answers at ``address`` (a ``HOST:PORT`` one is probed first, at once:
        :func:`probe_ray_address`), or it refused this client's token (one line each).
    """
    import ray

    started = False
    if not ray.is_initialized():
        probe_ray_address(address)
        if address:
            kwargs: dict[str, Any] = {"address": address}
        else:
            kwargs = {"num_cpus": workers, "include_dashboard": False}
        try:
            ray.init(log_to_driver=False, **kwargs)
        except ray.exceptions.AuthenticationError as err:  # a ConnectionError: first
            raise fail(
                "ray-address",
                address,
                "a cluster whose token this client has: RAY_AUTH_TOKEN, the file "
                "RAY_AUTH_TOKEN_PATH names, or ~/.ray/auth_token, copied from the head's "
                f"`ray get-auth-token` (docs/cluster.md) (Ray: {_one_line(err)})",
            ) from None
        except ConnectionError as err:  # no cluster at that address
            raise fail(
                "ray-address",
                address,
                "the address of a running Ray cluster (start one with `ray start --head`, "
                "docs/cluster.md), or leave --ray-address out for a local Ray "
                f"(Ray: {_one_line(err)})",
            ) from None
        started = True
    try:
        yield
    finally:
        if started:
            ray.shutdown()


def probe_ray_address(address: str | None, timeout: float = PROBE_TIMEOUT_S) -> None:
    """Refuse, in one line and at once, a ``HOST:PORT`` Ray address nothing listens at.

    A TCP connection to the host and port of ``HOST:PORT`` or ``ray://HOST:PORT`` must open
    within ``timeout`` seconds; other addresses (``None``, ``"auto"``, ``"local"``, other
    schemes) are left to ``ray.init``, which finds a running Ray or says it found none.

    Raises
    ------
    ConfigError
        The host has no address (DNS), refuses the connection or does not answer in time.
    """
    match = _HOST_PORT.fullmatch(address or "")
    if match is None:
        return
    host, port = match["host"].strip("[]"), int(match["port"])
    try:
        with socket.create_connection((host, port), timeout=timeout):
            return
    except socket.gaierror as err:
        why = f"no host named {host!r} ({err.strerror or err})"
    except TimeoutError:
        why = f"{host}:{port} did not answer within {timeout:g} s"
    except OSError as err:  # refused, unreachable network, port out of range
        why = f"{host}:{port}: {err.strerror or err}"
    raise fail(
        "ray-address",
        address,
        "the address of a running Ray cluster (start one with `ray start --head`, "
        f"docs/cluster.md), or leave --ray-address out for a local Ray ({why})",
    )


def _one_line(err: BaseException, limit: int = 300) -> str:
    """``err``'s message on one line, at most ``limit`` characters."""
    text = " ".join(str(err).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _run_ray(
    fn: Callable[..., Any],
    jobs: list[tuple],
    workers: int,
    address: str | None,
    done: Callable[[int, Any], None],
) -> None:
    """The jobs as ``ray.remote`` tasks (one CPU each), ``done(i, result)`` as each finishes."""
    import ray

    with ray_session(workers, address):
        remote = ray.remote(num_cpus=1)(fn)
        refs = [remote.remote(*job) for job in jobs]
        index = {ref: i for i, ref in enumerate(refs)}
        pending = list(refs)
        try:
            while pending:
                ready, pending = ray.wait(pending, num_returns=1)
                for ref in ready:
                    done(index[ref], ray.get(ref))
        except BaseException:
            for ref in pending:
                ray.cancel(ref)
            raise
