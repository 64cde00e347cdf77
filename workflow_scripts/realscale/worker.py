"""A warm worker for local runs: rule scripts run in forks of one process that has imported the heavy libraries.

A job's start-up is mostly imports: torch about 1.4-2.3 s, bpy 0.8 s, trimesh with scipy 0.8 s,
pandas 0.5 s. In the main job that start-up was about 40% of all job-seconds. For a local run
the workflow starts one worker (:func:`start`, from ``onstart``), which imports those libraries
once and then listens on a Unix socket. A rule script's first statement, :func:`hand_over`,
sends its job there: the worker forks, and the child takes the job's working directory,
environment, ``sys.path``, stdin/stdout/stderr and ``snakemake`` object and runs the script as
the job's own process would have. The job's process waits and exits with the child's status;
if it is killed, the child is killed too.

Only third-party modules are preloaded, never ``realscale``: a child imports the library from
disk, so an edit is always run. Without a worker (SLURM jobs, ``REALSCALE_WORKER=off``, a run
of few jobs, a worker not ready yet or gone, another Python, a benchmarked rule) the script
simply runs in its own process.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import pickle
import runpy
import selectors
import shutil
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import time
import traceback
from pathlib import Path

#: Set by the workflow in its jobs' environment: the socket of the run's worker.
SOCKET_ENV = "REALSCALE_WORKER_SOCKET"
#: Set by a user: ``off`` runs every job in its own process.
SWITCH_ENV = "REALSCALE_WORKER"
#: Set in a child, so that its script does not hand its job over again.
CHILD_ENV = "REALSCALE_WORKER_CHILD"
#: Imported once by the worker, in this order (a module that is not installed is skipped).
PRELOAD = (
    "numpy",
    "pandas",
    "PIL.Image",
    "yaml",
    "scipy.spatial",
    "trimesh",
    "onnxruntime",
    "bpy",
    "torch",
    "snakemake.iocontainers",
    "snakemake.logging",
)
#: The thread settings Snakemake gives a job's environment (its ``threads``). The libraries read
#: them once, at import or first use, so the worker is started with the values of a 1-thread
#: job and takes only jobs whose values match: a job of more threads runs in its own process.
THREAD_VARIABLES = (
    "OMP_NUM_THREADS",
    "GOTO_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
    "NUMEXPR_NUM_THREADS",
)
WORKER_THREADS = "1"
#: Runs with fewer jobs than this start no worker: its preload (~5 s of a core) would not pay.
MIN_JOBS = 10
#: A worker with no job for this long exits (the run's end stops it sooner).
IDLE_EXIT_S = 600.0

_HEADER = struct.Struct("!Q")
_STATUS = struct.Struct("!i")
#: Status the worker sends instead of running a job it must not run (another interpreter or threads).
REFUSED = -1000


def hand_over(snakemake) -> None:
    """Run this job in the run's warm worker and exit with its status; return if there is none.

    Call it first in a rule script, before the heavy imports, with the script's ``snakemake``.
    """
    path = os.environ.get(SOCKET_ENV)
    if not path or os.environ.get(CHILD_ENV) or getattr(snakemake, "bench_iteration", None) is not None:
        return
    script = sys.modules["__main__"].__dict__.get("__file__")
    if not script:
        return
    connection = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        connection.connect(path)
    except OSError:
        connection.close()
        return  # not ready yet, or gone: run here
    job = {
        "script": str(script),
        "cwd": os.getcwd(),
        "env": dict(os.environ),
        "sys_path": list(sys.path),
        "executable": sys.executable,
        "snakemake": pickle.dumps(snakemake),
    }
    payload = pickle.dumps(job)
    with connection:
        socket.send_fds(connection, [_HEADER.pack(len(payload))], [0, 1, 2])
        connection.sendall(payload)
        status = _receive_status(connection)
    if status == REFUSED:
        return
    if status is None:
        raise SystemExit(f"ERROR: the warm worker at {path} stopped while running {script}; rerun the job")
    if status < 0:  # the child died of a signal: die of the same one
        signal.signal(-status, signal.SIG_DFL)
        os.kill(os.getpid(), -status)
    raise SystemExit(status)


def _receive_exactly(connection: socket.socket, size: int) -> bytes | None:
    """``size`` bytes from ``connection``; None if it closes first."""
    data = bytearray()
    while len(data) < size:
        chunk = connection.recv(min(1 << 20, size - len(data)))
        if not chunk:
            return None
        data += chunk
    return bytes(data)


def _receive_status(connection: socket.socket) -> int | None:
    data = _receive_exactly(connection, _STATUS.size)
    return None if data is None else _STATUS.unpack(data)[0]


def _close_all(fds) -> None:
    for fd in fds:
        os.close(fd)


def _terminate(pid: int) -> None:
    try:
        os.kill(pid, signal.SIGTERM)
    except ProcessLookupError:
        pass


def _receive_job(connection: socket.socket) -> tuple[dict, list[int]]:
    message, fds, _, _ = socket.recv_fds(connection, _HEADER.size, 3)
    payload = _receive_exactly(connection, _HEADER.unpack(message)[0]) if len(message) == _HEADER.size else None
    if payload is None:
        _close_all(fds)
        raise ConnectionError("job message cut short")
    return pickle.loads(payload), fds


def _blender_session_folder() -> str | None:
    """Blender's session folder (``bpy.app.tempdir``) where bpy is loaded: each process that loads
    factory settings gets its own, and Blender removes it only at a normal exit."""
    return getattr(getattr(sys.modules.get("bpy"), "app", None), "tempdir", "") or None


def _run_child(job: dict, fds: list[int]) -> None:
    """In the forked child: become the job's process and run its script; never returns."""
    code = 1
    inherited = _blender_session_folder()
    try:
        for target, fd in zip((0, 1, 2), fds):
            os.dup2(fd, target)
            os.close(fd)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        os.environ.clear()
        os.environ.update(job["env"])
        os.environ[CHILD_ENV] = "1"
        tempfile.tempdir = None  # found again from the job's TMPDIR
        os.chdir(job["cwd"])
        sys.path[:] = job["sys_path"]
        sys.argv = [job["script"]]
        for name in [name for name in sys.modules if name == "realscale" or name.startswith("realscale.")]:
            del sys.modules[name]  # the job imports the library from disk
        snakemake = pickle.loads(job["snakemake"])
        runpy.run_path(job["script"], init_globals={"snakemake": snakemake}, run_name="__main__")
        code = 0
    except SystemExit as exc:
        if exc.code is None:
            code = 0
        elif isinstance(exc.code, int):
            code = exc.code
        else:
            print(exc.code, file=sys.stderr)
            code = 1
    except BaseException:
        traceback.print_exc()
        code = 1
    finally:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except Exception:
                pass
        own = _blender_session_folder()
        if own is not None and own != inherited:  # os._exit skips Blender's own clean-up
            shutil.rmtree(own, ignore_errors=True)
        os._exit(code)


def serve(path: str, parent_pid: int, preload=PRELOAD, idle_exit_s: float = IDLE_EXIT_S) -> None:
    """Import ``preload``, then fork one child per job arriving on the Unix socket ``path``.

    Exits when its parent (the Snakemake process) is gone, on SIGTERM, or after
    ``idle_exit_s`` without a job; a job still running then is killed.
    """
    started = time.perf_counter()
    for name in preload:
        try:
            importlib.import_module(name)
        except ImportError:
            print(f"worker: {name} is not installed; jobs import what they need themselves", file=sys.stderr)
    print(f"worker: preloaded {len(preload)} modules in {time.perf_counter() - started:.1f} s", file=sys.stderr)
    stopping = []
    signal.signal(signal.SIGTERM, lambda *_: stopping.append(True))
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    listener.bind(path + ".new")
    listener.listen(64)
    os.replace(path + ".new", path)  # clients see the socket only once it accepts
    selector = selectors.DefaultSelector()
    selector.register(listener, selectors.EVENT_READ, ("accept", None))
    running: dict[int, tuple[socket.socket, int]] = {}  # pid -> (connection, pidfd)
    last_job = time.monotonic()
    try:
        while not stopping and os.getppid() == parent_pid:
            if not running and time.monotonic() - last_job > idle_exit_s:
                break
            for key, _ in selector.select(timeout=1.0):
                kind, pid = key.data
                if kind == "accept":
                    connection, _ = listener.accept()
                    _start_job(connection, selector, listener, running)
                    last_job = time.monotonic()
                elif kind == "exited":
                    connection, pidfd = running.pop(pid)
                    _, wait_status = os.waitpid(pid, 0)
                    selector.unregister(pidfd)
                    os.close(pidfd)
                    if connection.fileno() in selector.get_map():
                        selector.unregister(connection)
                    try:
                        # minus the signal for a child killed by one
                        connection.sendall(_STATUS.pack(os.waitstatus_to_exitcode(wait_status)))
                    except OSError:
                        pass  # the job's process is gone already
                    connection.close()
                    last_job = time.monotonic()
                elif kind == "client":  # the job's process went away: stop its child
                    selector.unregister(key.fileobj)
                    _terminate(pid)
    finally:
        for pid in running:
            _terminate(pid)
        listener.close()
        Path(path).unlink(missing_ok=True)
        with contextlib.suppress(OSError):  # the folder start() made, also when its run was killed
            os.rmdir(os.path.dirname(path))


def _start_job(connection, selector, listener, running) -> None:
    """Fork a child for the job on ``connection``, or refuse it (or drop it when malformed)."""
    connection.settimeout(10.0)  # a client sends its job at once; never hang the worker on one
    try:
        job, fds = _receive_job(connection)
        connection.settimeout(None)
    except (OSError, ConnectionError, pickle.UnpicklingError, EOFError) as exc:
        print(f"worker: dropped a malformed job ({exc})", file=sys.stderr)
        connection.close()
        return
    env = job.get("env", {})
    runnable = job.get("executable") == sys.executable and all(
        env.get(name) == os.environ.get(name) for name in THREAD_VARIABLES
    )
    if not runnable or len(fds) != 3:
        _close_all(fds)
        connection.sendall(_STATUS.pack(REFUSED))
        connection.close()
        return
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    pid = os.fork()
    if pid == 0:
        selector.close()
        listener.close()
        for other, pidfd in running.values():
            other.close()
            os.close(pidfd)
        connection.close()
        _run_child(job, fds)
    _close_all(fds)
    pidfd = os.pidfd_open(pid)
    running[pid] = (connection, pidfd)
    selector.register(pidfd, selectors.EVENT_READ, ("exited", pid))
    selector.register(connection, selectors.EVENT_READ, ("client", pid))


def wanted(job_count: int, local: bool) -> bool:
    """Whether a run should start a worker: a local run of at least MIN_JOBS jobs, unless
    ``REALSCALE_WORKER`` is ``off`` (never) or ``on`` (whatever the count)."""
    switch = os.environ.get(SWITCH_ENV, "auto").lower()
    if switch not in ("auto", "on", "off"):
        raise ValueError(f"{SWITCH_ENV}={switch!r}: use auto, on or off")
    return local and switch != "off" and (switch == "on" or job_count >= MIN_JOBS)


def worker_environment(scripts_dir: str | os.PathLike) -> dict[str, str]:
    """This process's environment for a worker: 1-thread settings, ``scripts_dir`` importable."""
    env = {
        **os.environ,
        **{name: WORKER_THREADS for name in THREAD_VARIABLES},
        "PYTHONPATH": os.pathsep.join([str(scripts_dir), os.environ.get("PYTHONPATH", "")]),
    }
    env.pop(SOCKET_ENV, None)
    return env


def start(scripts_dir: str | os.PathLike, log_path: str | os.PathLike) -> tuple[subprocess.Popen, str]:
    """Start a worker for this process's run; returns it and its socket path (set as ``SOCKET_ENV``).

    The worker runs this interpreter with ``scripts_dir`` on its path and writes its messages
    to ``log_path``. Jobs hand themselves over once it has preloaded and bound its socket.
    """
    folder = tempfile.mkdtemp(prefix="realscale-worker-")
    path = os.path.join(folder, "socket")
    Path(log_path).parent.mkdir(parents=True, exist_ok=True)
    with open(log_path, "w") as log:
        process = subprocess.Popen(
            [sys.executable, "-m", "realscale.worker", path, str(os.getpid())],
            stdin=subprocess.DEVNULL,
            stdout=log,
            stderr=log,
            env=worker_environment(scripts_dir),
            start_new_session=True,  # a Ctrl-C reaches the jobs' processes, which stop their children
        )
    os.environ[SOCKET_ENV] = path
    return process, path


def stop(process: subprocess.Popen, path: str) -> None:
    """Stop a worker from :func:`start` and remove its socket folder."""
    os.environ.pop(SOCKET_ENV, None)
    if process.poll() is None:
        process.terminate()
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
    Path(path).unlink(missing_ok=True)
    try:
        os.rmdir(os.path.dirname(path))
    except OSError:
        pass


if __name__ == "__main__":
    serve(sys.argv[1], int(sys.argv[2]))
