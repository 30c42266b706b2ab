"""
The loop thread: the sample clock, and every callback of a process's nodes with it.

ros2_control's controller_manager in one thread: it owns the sample clock (absolute
deadlines on CLOCK_MONOTONIC, overruns counted and the missed periods skipped), and at
each deadline it runs the ticks registered with :meth:`LoopThread.add_tick` (a plant's
or the rig clock's sample: sense, then, by hand-over in memory, reference, law,
scheduler, valves), then releases what the cycle queued for DDS (the outbox).  Between
deadlines it runs what the executor's thread hands it: every subscription, timer and
service callback of the hosted nodes (NodeBase wraps them with :meth:`wrap`), one
at a time, so the nodes' state is only ever touched from this thread and no callback
runs while a sample is computed.  Parameters, services, diagnostics, discovery and
every DDS delivery stay on the executor's thread, which only hands work over
(subscriptions and timers without waiting, services waiting for their response).

A process runs a loop thread when it hosts a node with a sample clock (a realtime
plant, the rig clock, a sensor driver on its own timer: ``runs_sample_clock``).  A
process without one (lockstep, whose samples follow messages, not time; a controller
or a recorder on its own) has none: its callbacks run on the executor's thread as
rclpy runs them, and a handed-off call is a plain call.  Every cross-thread hand-off
costs wake-ups, which on a VM whose idle CPUs sleep deeply take milliseconds.

Per cycle it measures the wake-up latency (start minus deadline) and the execution
time (end minus start), as cactus-rt and controller_manager do; :meth:`stats` gives
their p50 / p99 / max and the overrun count for /diagnostics.  ``priority``: the
thread alone (not the executor's or DDS's threads) runs SCHED_FIFO; its timer slack
is 1 ns (the kernel's default 50 us would be added to every wake-up).
"""

import ctypes
import os
import queue
import sys
import threading
import time

import numpy as np

#: How many cycles the statistics keep (a ring: the last 2^16 cycles, 131 s at 500 Hz).
STATS_CYCLES = 1 << 16
#: Python hands the interpreter to another thread at most this often (s): the loop
#: thread waits this long at worst for a thread that runs Python when it wakes.
SWITCH_INTERVAL = 1e-4
PR_SET_TIMERSLACK = 29
PR_SET_NAME = 15


class _Call:
    """A callback posted from another thread, with its result."""

    __slots__ = ('fn', 'args', 'done', 'result', 'error')

    def __init__(self, fn, args, wait):
        self.fn, self.args = fn, args
        self.done = threading.Event() if wait else None
        self.result = self.error = None

    def run(self):
        try:
            self.result = self.fn(*self.args)
        except BaseException as exc:  # noqa: B902 - handed back to the waiting thread
            self.error = exc
            if self.done is None:
                raise
        finally:
            if self.done is not None:
                self.done.set()


class LoopThread:
    """The one thread that runs a process's nodes (see the module docstring)."""

    def __init__(self, name='sample_loop', priority=None, on_error=None):
        self.name = name
        self.priority = priority
        self.on_error = on_error
        self.inbox = queue.SimpleQueue()
        self.ticks = []
        self.period_ns = None
        self.next_ns = None
        self.thread = None
        self.ident = None
        self.stopping = False
        self.cycles = 0
        self.overruns = 0
        self.skipped = 0
        self.wakeup = np.zeros(STATS_CYCLES)
        self.exec = np.zeros(STATS_CYCLES)
        self.after_cycle = []        # called after each cycle (the outbox's release)
        self.notes = []              # what the thread's set-up did (FIFO, slack)
        self.error = None
        self._ready = threading.Event()

    # --- from any thread ---------------------------------------------------------
    @property
    def active(self):
        """Tell whether the thread runs (callbacks are handed to it)."""
        return self.thread is not None and not self.stopping

    def start(self):
        """Start the thread (once) and wait until its set-up is done (``notes``)."""
        if self.thread is None:
            self.thread = threading.Thread(target=self._run, name=self.name, daemon=True)
            self.thread.start()
            self._ready.wait(5.0)

    def on_loop(self):
        """Tell whether the caller runs on the loop thread."""
        return threading.get_ident() == self.ident

    def post(self, fn, *args):
        """Run fn(*args) on the loop thread later, in arrival order (now if it does not run)."""
        if self.active:
            self.inbox.put(_Call(fn, args, False))
        else:
            fn(*args)

    def call(self, fn, *args):
        """Run fn(*args) on the loop thread and return its result (here if already on it)."""
        if not self.active or self.on_loop():
            return fn(*args)
        c = _Call(fn, args, True)
        self.inbox.put(c)
        while not c.done.wait(0.5):
            if self.stopping or not self.thread.is_alive():
                return None
        if c.error is not None:
            raise c.error
        return c.result

    def wrap(self, fn, nargs):
        """
        Return a callable of ``nargs`` arguments that runs ``fn`` on the loop thread.

        A subscription or timer callback (0 or 1 argument) is handed over without
        waiting; a service callback (2) waits for its response.  While the thread does
        not run, ``fn`` runs in the caller's thread.
        """
        if fn is None or getattr(fn, '_on_loop_thread', False):
            return fn
        loop = self
        if nargs == 0:
            def on_loop():
                if loop.active and not loop.on_loop():
                    loop.inbox.put(_Call(fn, (), False))
                    return None
                return fn()
        elif nargs == 1:
            def on_loop(a):
                if loop.active and not loop.on_loop():
                    loop.inbox.put(_Call(fn, (a,), False))
                    return None
                return fn(a)
        else:
            def on_loop(a, b):
                return loop.call(fn, a, b)
        on_loop._on_loop_thread = True
        on_loop.__wrapped__ = fn
        return on_loop

    def add_tick(self, period_s, tick):
        """
        Run ``tick()`` at every sample deadline from now on (the first one now).

        Every tick of a process shares one grid: the first call sets the period,
        starts the thread and the deadlines; later ticks join the next cycle (same
        period only).
        """
        period_ns = int(round(period_s * 1e9))
        if self.period_ns is not None and period_ns != self.period_ns:
            raise ValueError(f'one sample clock per process: period {period_s} s, the '
                             f'clock runs {self.period_ns * 1e-9} s')
        if self.period_ns is None:
            self.period_ns = period_ns
            self.next_ns = time.monotonic_ns()
        self.ticks.append(tick)

    def remove_tick(self, tick):
        """Stop calling ``tick`` (a plant that finished)."""
        if tick in self.ticks:
            self.ticks.remove(tick)

    def stop(self, timeout=5.0):
        """Let the current cycle or callback finish, then end the thread."""
        self.stopping = True
        self.inbox.put(None)
        if self.thread is not None and self.thread is not threading.current_thread():
            self.thread.join(timeout)
        trace = os.environ.get('PNEUMATIC_LOOP_TRACE')
        if trace and self.cycles:
            n = min(self.cycles, STATS_CYCLES)
            np.savez(f'{trace}.{os.getpid()}.npz', wakeup_ns=self.wakeup[:n],
                     exec_ns=self.exec[:n], overruns=self.overruns, skipped=self.skipped)

    def stats(self):
        """Return {cycles, overruns, wake-up and execution p50/p99/max (us)} of the clock."""
        n = min(self.cycles, STATS_CYCLES)
        out = {'cycles': self.cycles, 'cycle_overruns': self.overruns,
               'cycle_periods_skipped': self.skipped}
        if n:
            for name, arr in (('wakeup', self.wakeup), ('exec', self.exec)):
                p50, p99 = np.percentile(arr[:n], [50, 99])
                out[f'cycle_{name}_p50_us'] = f'{p50 * 1e-3:.0f}'
                out[f'cycle_{name}_p99_us'] = f'{p99 * 1e-3:.0f}'
                out[f'cycle_{name}_max_us'] = f'{arr[:n].max() * 1e-3:.0f}'
        return out

    # --- on the loop thread ------------------------------------------------------
    def _setup(self):
        self.ident = threading.get_ident()
        if self.priority:
            try:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.priority))
                self.notes.append(f'loop thread SCHED_FIFO priority {self.priority}')
            except (ValueError, OSError) as exc:
                self.notes.append(f'cannot run the loop thread at SCHED_FIFO priority '
                                  f'{self.priority}: {exc} (needs root or CAP_SYS_NICE, '
                                  f'and an rtprio limit: ulimit -r)')
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_NAME, ctypes.c_char_p(self.name.encode()[:15]), 0, 0, 0)
            if libc.prctl(PR_SET_TIMERSLACK, 1, 0, 0, 0) == 0:
                self.notes.append(f'loop thread {self.name} (tid {threading.get_native_id()}): '
                                  'timer slack 1 ns')
        except (OSError, AttributeError):
            pass
        if sys.getswitchinterval() > SWITCH_INTERVAL:
            sys.setswitchinterval(SWITCH_INTERVAL)

    def _run(self):
        profile = os.environ.get('PNEUMATIC_NODE_PROFILE')
        if not profile:
            return self._serve()
        import cProfile
        prof = cProfile.Profile()
        prof.enable()
        try:
            return self._serve()
        finally:
            prof.disable()
            prof.dump_stats(f'{profile}.{self.name}.{os.getpid()}.prof')

    def _serve(self):
        try:
            self._setup()
        finally:
            self._ready.set()
        inbox = self.inbox
        try:
            while not self.stopping:
                if self.ticks and self.next_ns is not None:
                    wait = self.next_ns - time.monotonic_ns()
                    if wait <= 0:
                        self._cycle()
                        continue
                    try:
                        item = inbox.get(timeout=wait * 1e-9)
                    except queue.Empty:
                        continue
                else:
                    item = inbox.get()
                if item is None:
                    break
                item.run()
                for fn in self.after_cycle:
                    fn()
        except BaseException as exc:  # noqa: B902 - reported to the process, which ends
            self.error = exc
            if self.on_error is not None and not self.stopping:
                self.on_error(exc)
            else:
                raise

    def _cycle(self):
        deadline = self.next_ns
        start = time.monotonic_ns()
        for tick in list(self.ticks):
            tick()
        end = time.monotonic_ns()
        i = self.cycles % STATS_CYCLES
        self.wakeup[i] = start - deadline
        self.exec[i] = end - start
        self.cycles += 1
        for fn in self.after_cycle:
            fn()
        period = self.period_ns
        nxt = deadline + period
        now = time.monotonic_ns()
        if nxt <= now:
            missed = (now - nxt) // period + 1
            self.overruns += 1
            self.skipped += missed
            nxt += missed * period
        self.next_ns = nxt
