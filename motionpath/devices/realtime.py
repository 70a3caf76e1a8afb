"""Real-time options for the pacing loop, where the OS allows them (Linux).

    with realtime(Realtime(), say) as applied:   # applied: what took effect, in words
                                                 # (Realtime: motionpath.model.device)
        streamer.run()

* `priority`: the loop's thread runs under SCHED_FIFO at this priority (1-99, default 20), so
  no ordinary process preempts it (needs CAP_SYS_NICE or an `rtprio` limit; Linux keeps 5% of
  each second for other tasks, `sched_rt_runtime_us`, so a spinning loop cannot lock the
  machine up). Keep it below the kernel's interrupt threads (FIFO 50): a loop that busy-waits
  for a reply at their priority starves the thread that would deliver the reply.
* `lock_memory`: mlockall(2) keeps the process's pages in RAM, so a page fault never stalls a
  cycle (MCL_FUTURE too only where the memlock limit cannot make a later allocation fail).
* `cpu`: the loop is pinned to this CPU (an index into the CPUs the process may use; -1 the
  last), and the simulators it started (its child processes) to the others, so the loop and
  the device it talks to do not take turns on one core.
* Python's cyclic garbage collector is frozen during every stream anyway
  (`streamer.gc_paused`).

Each option that the OS refuses is said (with the fix) and the stream goes on without it; all
are undone when the block ends. The effect of each is measured in bench/bench_stream.py.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import os
import resource
from collections.abc import Callable, Iterator

from motionpath.model.device import Realtime

MCL_CURRENT, MCL_FUTURE = 1, 2
#: The pacer's spin under SCHED_FIFO: a FIFO thread's sleep wakes within ~0.03 ms, while one
#: that spins whole periods (1 kHz and up) is throttled for 50 ms each second by the kernel's
#: real-time bandwidth limit (measured: bench/RESULTS.md, "real-time options").
FIFO_SPIN_S = 0.00005


def under_fifo() -> bool:
    """Whether the calling thread runs under SCHED_FIFO."""
    return hasattr(os, "sched_getscheduler") and os.sched_getscheduler(0) == getattr(
        os, "SCHED_FIFO", -1
    )


def child_pids(pid: int | None = None) -> list[int]:
    """The child processes of `pid` (default: this process), from /proc (empty elsewhere)."""
    pid = os.getpid() if pid is None else pid
    found: list[int] = []
    try:
        tasks = os.listdir(f"/proc/{pid}/task")
    except OSError:
        return found
    for tid in tasks:
        try:
            with open(f"/proc/{pid}/task/{tid}/children") as f:
                found += [int(p) for p in f.read().split()]
        except OSError:
            continue
    return found


def _libc():
    return ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)


@contextlib.contextmanager
def realtime(
    settings: Realtime | None, say: Callable[[str], None] = lambda _text: None
) -> Iterator[list[str]]:
    """Apply `settings` to the calling thread and process until the block ends; yields the list
    of what took effect (empty for None)."""
    applied: list[str] = []
    if settings is None:
        yield applied
        return
    with contextlib.ExitStack() as undo:
        if settings.cpu is not None:
            _pin(settings.cpu, applied, say, undo)
        if settings.lock_memory:
            _lock(applied, say, undo)
        if settings.priority:
            _fifo(settings.priority, applied, say, undo)
            if settings.cpu is None and under_fifo():
                say("realtime: SCHED_FIFO without `cpu:` shares the loop's core with everything "
                    "else: a loop late every cycle never sleeps, and a device's simulator or the "
                    "kernel's tty worker on that core starves (replies stop coming); give `cpu: "
                    "-1` too (bench/RESULTS.md, real-time options)")  # fmt: skip
        yield applied


def after_open(
    settings: Realtime, say: Callable[[str], None], stack: contextlib.ExitStack
) -> Callable[[Callable[[str], None]], None]:
    """A runner's `after_open` hook: enter `realtime(settings)` on `stack` once the devices are
    open (so their simulators and the SDKs' threads are already started and pinned away), and
    log what took effect through the runner's `event` and `say`."""

    def enter(event: Callable[[str], None]) -> None:
        applied = stack.enter_context(realtime(settings, say))
        if applied:
            event("realtime: " + ", ".join(applied))
            say("realtime: " + ", ".join(applied))

    return enter


def _pin(cpu: int, applied: list[str], say, undo: contextlib.ExitStack) -> None:
    if not hasattr(os, "sched_setaffinity"):
        say("realtime: CPU pinning is not available on this OS; running unpinned")
        return
    allowed = sorted(os.sched_getaffinity(0))
    if len(allowed) < 2:
        say("realtime: one CPU only: nothing to pin away from")
        return
    try:
        mine = allowed[cpu]
    except IndexError:
        say(f"realtime: cpu {cpu} is not one of the {len(allowed)} CPUs this process may use")
        return
    others = set(allowed) - {mine}
    os.sched_setaffinity(0, {mine})
    undo.callback(os.sched_setaffinity, 0, set(allowed))
    moved = []
    for child in child_pids():
        try:
            before = os.sched_getaffinity(child)
            os.sched_setaffinity(child, others)
        except OSError:
            continue
        moved.append(child)
        undo.callback(_restore_affinity, child, before)
    where = f"; the simulators ({len(moved)}) on CPU {sorted(others)}" if moved else ""
    applied.append(f"pinned to CPU {mine}{where}")


def _restore_affinity(pid: int, cpus: set[int]) -> None:
    with contextlib.suppress(OSError):  # the child may have ended first
        os.sched_setaffinity(pid, cpus)


def _lock(applied: list[str], say, undo: contextlib.ExitStack) -> None:
    soft, _ = resource.getrlimit(resource.RLIMIT_MEMLOCK)
    unlimited = soft == resource.RLIM_INFINITY or os.geteuid() == 0
    flags = MCL_CURRENT | (MCL_FUTURE if unlimited else 0)
    libc = _libc()
    if libc.mlockall(flags) != 0:
        err = ctypes.get_errno()
        say(f"realtime: could not lock memory ({os.strerror(err)}): raise the memlock limit "
            "(ulimit -l, or `memlock` in /etc/security/limits.conf)")  # fmt: skip
        return
    undo.callback(libc.munlockall)
    applied.append("memory locked" + ("" if flags & MCL_FUTURE else " (what is mapped now)"))


def _fifo(priority: int, applied: list[str], say, undo: contextlib.ExitStack) -> None:
    if not hasattr(os, "sched_setscheduler"):
        say("realtime: SCHED_FIFO is not available on this OS")
        return
    policy, param = os.sched_getscheduler(0), os.sched_getparam(0)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, ValueError) as exc:
        say(f"realtime: could not run under SCHED_FIFO ({exc}): give the user an `rtprio` limit "
            "(/etc/security/limits.conf) or CAP_SYS_NICE")  # fmt: skip
        return
    undo.callback(os.sched_setscheduler, 0, policy, param)
    applied.append(f"SCHED_FIFO priority {priority}")
