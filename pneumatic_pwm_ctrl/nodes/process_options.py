"""
The realtime options of a node process: FIFO priority, CPUs, memory lock, GC, DMA latency.

:func:`add_process_options` adds them to a node's command line, :func:`process_setup`
applies them and says what was done (each setting the OS refuses is reported with
its reason and the process goes on).  SCHED_FIFO goes to the loop thread alone
(sample_path/loop_thread.py), or to the executor thread of a process without a
sample clock (:func:`main_thread_priority`), never to rclpy's or Fast DDS's threads
(:func:`demote_other_threads`).
"""

import os
import threading


def add_process_options(parser):
    """Add the realtime options every node process takes (see process_setup)."""
    g = parser.add_argument_group('realtime settings of the process')
    g.add_argument('--rt-priority', type=int, metavar='N',
                   help='run the loop thread (sample clock, laws, hand-over) under '
                        'SCHED_FIFO at priority N (1-99; needs CAP_SYS_NICE); the '
                        "executor's and DDS's threads stay at normal priority")
    g.add_argument('--cpu-dma-latency', type=int, metavar='US',
                   help='hold /dev/cpu_dma_latency at US microseconds while the process '
                        'runs (0: keep the CPUs out of deep idle states, as cyclictest '
                        'does; needs root)')
    g.add_argument('--cpus', metavar='LIST',
                   help='pin the process to these CPUs, e.g. 1 or 0,1')
    g.add_argument('--mlock', action='store_true',
                   help='lock the process memory (mlockall), no page faults on the path')
    g.add_argument('--gc', choices=('default', 'freeze', 'off'), default='freeze',
                   help="after set-up: 'freeze' moves every object built so far out of the "
                        "collector's view (gc.freeze), 'off' also disables it; default "
                        'freeze')
    return parser


_DMA_LATENCY_FD = []


def main_thread_priority(priority):
    """Run the calling (main, executor) thread at SCHED_FIFO ``priority``; say what was done."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        demote_other_threads()
        return f'SCHED_FIFO priority {priority} (the executor thread: no sample clock here)'
    except (ValueError, OSError) as exc:
        return (f'cannot use SCHED_FIFO priority {priority}: {exc} (needs root or '
                f'CAP_SYS_NICE, and an rtprio limit: ulimit -r)')


def demote_other_threads():
    """
    Put every thread but the calling one back to SCHED_OTHER if it runs SCHED_FIFO.

    A thread inherits its creator's policy: threads that rclpy or Fast DDS start from
    the FIFO executor thread after it was raised would run FIFO too.  spin_nodes calls
    this again every 0.2 s for the first seconds of a run.  Returns how many it demoted.
    """
    me = threading.get_native_id()
    n = 0
    for tid in (int(t) for t in os.listdir('/proc/self/task')):
        if tid == me:
            continue
        try:
            if os.sched_getscheduler(tid) == os.SCHED_FIFO:
                os.sched_setscheduler(tid, os.SCHED_OTHER, os.sched_param(0))
                n += 1
        except OSError:                 # ended meanwhile, or not ours to change
            pass
    return n


def hold_cpu_dma_latency(us):
    """Request a CPU wake-up latency of ``us`` microseconds for the process's lifetime."""
    import struct
    try:
        fd = os.open('/dev/cpu_dma_latency', os.O_WRONLY)
        os.write(fd, struct.pack('i', int(us)))
    except OSError as exc:
        return f'cannot hold /dev/cpu_dma_latency at {us} us: {exc} (needs root)'
    _DMA_LATENCY_FD.append(fd)      # held open until the process exits
    return f'/dev/cpu_dma_latency held at {us} us'


def process_setup(opts):
    """
    Apply the realtime options of a process; return the lines that say what was done.

    Each setting the OS refuses is reported with the reason and the process goes on.
    """
    import ctypes
    import gc
    out = []
    if opts.cpus:
        try:
            cpus = {int(c) for c in opts.cpus.split(',') if c.strip()}
            # Every thread (rclpy's, Fast DDS's, the executor's); threads started later
            # inherit the mask of the thread that starts them.
            for tid in sorted(int(t) for t in os.listdir('/proc/self/task')):
                try:
                    os.sched_setaffinity(tid, cpus)
                except ProcessLookupError:      # a thread that ended meanwhile
                    pass
            out.append(f'pinned to CPUs {sorted(cpus)}')
        except (ValueError, OSError) as exc:
            out.append(f'cannot pin to CPUs {opts.cpus!r}: {exc}')
    # --rt-priority: the loop thread alone runs SCHED_FIFO (sample_path/loop_thread.py),
    # or the executor's thread in a process without a sample clock (spin_nodes).
    if getattr(opts, 'cpu_dma_latency', None) is not None:
        out.append(hold_cpu_dma_latency(opts.cpu_dma_latency))
    if opts.mlock:
        libc = ctypes.CDLL(None, use_errno=True)
        mcl_current, mcl_future = 1, 2
        if libc.mlockall(mcl_current | mcl_future) == 0:
            out.append('memory locked (mlockall)')
        else:
            err = ctypes.get_errno()
            out.append(f'cannot lock memory: {os.strerror(err)} (ulimit -l, CAP_IPC_LOCK)')
    if opts.gc in ('freeze', 'off'):
        gc.collect()
        gc.freeze()
        if opts.gc == 'off':
            gc.disable()
        out.append(f'garbage collector: {opts.gc}')
    return out
