"""Fork-per-case execution: each task runs in its own child; crashes, hangs and unclean exits are outcomes.

The runner process is single-threaded (it forks; the FMUs' binaries are
loaded, no instance exists).  A child runs its task with a ``Channel``: it
writes the FMI call it is about to make into a page of memory shared with
the runner (``mark``: no system call, and a crash or a hang still names the
call) and sends JSON lines through a pipe (``emit``: a case's records when it
is done).  Then it sends ``{"done": true}``, runs ``gc.collect()``, sends
``{"collected": true}`` and leaves through a normal interpreter exit
(``raise SystemExit(0)``: Python finalization, atexit, the C libraries'
destructors), which is where a corrupted heap shows.  The parent reads the
pipes of up to ``jobs`` children at once and classifies:

    clean    exit code 0 after "collected"
    crash    killed by a signal or exited non-zero before "done"
    unclean  "done" came, then a signal or a non-zero exit (gc, finalization)
    hang     still running at its deadline (killed)
    exception  the task raised (a harness error, or an FMU result that broke it)

Nothing between ``fork`` and the top of the runner may hold a ``finally`` or
``with`` block: the child's SystemExit unwinds through the parent's frames.
"""

import gc
import json
import mmap
import os
import select
import signal
import sys
import tempfile
import time
import traceback
from collections import deque
from dataclasses import dataclass, field


@dataclass
class Task:
    name: str
    run: object            # run(channel) in the child
    timeout: float
    subcases: tuple = ()   # names of the cases a batch runs (each announced by {"case": name})
    fmi: int = 2           # the FMI version of the FMUs it calls


@dataclass
class Outcome:
    name: str
    exit: str = ""         # clean, crash, unclean, hang, exception
    detail: str = ""       # signal / exit code / exception text / stderr tail
    last_call: str = ""    # the call in progress when the child died or hung (its last mark)
    last_case: str = ""
    ambiguous: list = field(default_factory=list)  # fuzz: sequences stopped at a reused address
    records: list = field(default_factory=list)   # (case name, record)
    seconds: float = 0.0
    cpu: float = 0.0       # the child's CPU time, s
    pid: int = 0

    @property
    def failed(self):
        return self.exit != "clean" or any(r["problem"] for _, r in self.records)


MARK_SIZE = 4096


class Channel:
    """A child's way to the runner: ``emit`` a JSON message, ``mark`` the call in progress."""

    def __init__(self, fd, page):
        self.fd, self.page = fd, page

    def emit(self, message):
        data = (json.dumps(message) + "\n").encode()
        while data:
            data = data[os.write(self.fd, data):]

    def mark(self, text):
        data = text.encode("utf-8", "replace")[:MARK_SIZE - 1] + b"\0"
        self.page[:len(data)] = data


class Quiet:
    """A channel to nowhere (hosts of threads, whose calls a case judges itself)."""

    def emit(self, message):
        pass

    def mark(self, text):
        pass


def _read_mark(page):
    return bytes(page[:MARK_SIZE]).split(b"\0", 1)[0].decode("utf-8", "replace")


def _child(task, write_fd, page, err_fd, other_fds):
    for fd in other_fds:
        os.close(fd)
    os.dup2(err_fd, 2)
    channel = Channel(write_fd, page)
    channel.emit({"pid": os.getpid()})  # names the child in a valgrind log
    code = 0
    try:
        task.run(channel)
        channel.emit({"done": True})
    except Exception:  # a broken case: reported as such, the process still exits normally
        channel.emit({"exception": traceback.format_exc()[-3000:]})
        code = 3
    channel.mark("gc.collect() and interpreter exit")
    gc.collect()
    channel.emit({"collected": True})
    raise SystemExit(code)


@dataclass
class _Running:
    task: Task
    pid: int
    fd: int
    err: object
    started: float
    page: object
    buffer: bytes = b""
    lines: list = field(default_factory=list)


def _start(task, running):
    read_fd, write_fd = os.pipe()
    err = tempfile.TemporaryFile()
    page = mmap.mmap(-1, MARK_SIZE)  # shared with the child
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid == 0:
        os.close(read_fd)
        _child(task, write_fd, page, err.fileno(), [r.fd for r in running.values()])
    os.close(write_fd)
    running[read_fd] = _Running(task, pid, read_fd, err, time.monotonic(), page)


def _finish(run, exit_status, hung):
    outcome = Outcome(run.task.name, seconds=time.monotonic() - run.started)
    messages = [json.loads(line) for line in run.lines if line.strip()]
    case = ""
    done = collected = False
    outcome.last_call = _read_mark(run.page)
    run.page.close()
    for message in messages:
        if "case" in message:
            case = outcome.last_case = message["case"]
        elif "ambiguous" in message:
            outcome.ambiguous.append(f"{case}: {message['ambiguous']}")
        elif "records" in message:
            outcome.records.extend((case, record) for record in message["records"])
        elif "pid" in message:
            outcome.pid = message["pid"]
        elif "done" in message:
            done = True
        elif "collected" in message:
            collected = True
        elif "exception" in message:
            outcome.exit, outcome.detail = "exception", message["exception"]
    run.err.seek(0)
    stderr_tail = run.err.read()[-1500:].decode("utf-8", "replace")
    run.err.close()
    if outcome.exit == "exception":
        return outcome
    if hung:
        outcome.exit, outcome.detail = "hang", f"killed after {run.task.timeout:g} s"
    elif os.WIFSIGNALED(exit_status) or os.WEXITSTATUS(exit_status) != 0:
        how = (f"signal {signal.Signals(os.WTERMSIG(exit_status)).name}" if os.WIFSIGNALED(exit_status)
               else f"exit code {os.WEXITSTATUS(exit_status)}")
        outcome.exit = "unclean" if done else "crash"
        outcome.detail = f"{how}{' after gc.collect()' if collected else ''}; stderr: {stderr_tail.strip()[-600:]}"
    else:
        outcome.exit = "clean" if collected else "crash"
    return outcome


def run_tasks(tasks, jobs=2):
    """Run every task in its own child, ``jobs`` at a time; their outcomes, in the order of ``tasks``."""
    if not tasks:
        return []
    gc.collect()
    gc.freeze()  # the runner's objects stay out of the children's collections: no copy-on-write of its heap
    queue, running, outcomes = deque(tasks), {}, {}
    while queue or running:
        while queue and len(running) < jobs:
            _start(queue.popleft(), running)
        now = time.monotonic()
        wait = min(r.started + r.task.timeout for r in running.values()) - now
        readable, _, _ = select.select(list(running), [], [], max(wait, 0.0))
        for fd in readable:
            run = running[fd]
            data = os.read(fd, 1 << 16)
            if data:
                run.buffer += data
                *complete, run.buffer = run.buffer.split(b"\n")
                run.lines.extend(line.decode() for line in complete)
                continue
            del running[fd]
            os.close(fd)
            _, exit_status, usage = os.wait4(run.pid, 0)
            outcomes[run.task.name] = _finish(run, exit_status, hung=False)
            outcomes[run.task.name].cpu = usage.ru_utime + usage.ru_stime
        now = time.monotonic()
        for fd, run in list(running.items()):
            if now >= run.started + run.task.timeout:
                os.kill(run.pid, signal.SIGKILL)
                os.waitpid(run.pid, 0)
                del running[fd]
                os.close(fd)
                outcomes[run.task.name] = _finish(run, 0, hung=True)
    return [outcomes[t.name] for t in tasks]
