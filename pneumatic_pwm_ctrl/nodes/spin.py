"""
Run the nodes of one process until its run ends: run_node, spin_nodes, the end rule.

:func:`run_node` is every node executable's main(); :func:`spin_nodes` hosts one or
more nodes on the process's sample path (nodes/sample_path: the in-process
hand-over, the loop thread, the DDS outbox) under the EventsExecutor, applies the
process options, and ends by the run's end rule (:func:`_end_rule`): a node that
fails, a node without an end of its own that finishes, or, once every plant has run
its duration, the recorder closing its bag.
"""

import os
import sys
import time

from .node_cli import node_factory, parse_cli, warn_unknown_overrides  # noqa: F401
from .process_options import demote_other_threads, main_thread_priority, process_setup
from .sample_path import bus as sample_bus


def run_node(node_factory_, prog, description, argv=None, kind=None):
    """ros2/demos-shaped main of one node: init, build, EventsExecutor spin, shutdown."""
    argv, opts = parse_cli(prog, description, argv, kind)
    return spin_nodes([(node_factory_, None, kind or prog)], prog, argv, opts)


def share_time_source(nodes):
    """
    Let the nodes of one process follow /clock through the first node's subscription.

    With use_sim_time every rclpy node subscribes /clock itself: in a composed process
    each sample's /clock would be taken and converted once per node.  The other
    nodes' clocks are attached to the first node's TimeSource (rclpy's own mechanism
    for several clocks) and their own /clock subscriptions dropped; their time is the
    same.  Only when every node uses sim time (one clock_mode per process).
    """
    if len(nodes) < 2 or not all(n.get_parameter('use_sim_time').value for n in nodes):
        return
    first = nodes[0]._time_source     # rclpy keeps a node's TimeSource here
    for node in nodes[1:]:
        node._time_source.detach_node()
        first.attach_clock(node.get_clock())


def _end_rule(nodes):
    """
    Return (stop future, retiring list) of a process hosting ``nodes``.

    A run ends when a node fails (non-zero ``exit_code``) or finishes although it has
    no end of its own (a controller); nodes with an end of their own (``finite_run``:
    the plants and the rig clock after their duration) end it once all of them finished.
    A process hosting the recorder (``records_run``) ends when the recording ends (the
    recorder closes the bag after the plants stopped and the last messages came in);
    the nodes that finished normally before it are retired from the graph
    (``retiring``: closed and destroyed, so that a finished plant's /clock publisher
    goes and a lockstep recorder does not wait for it).
    """
    from rclpy.task import Future
    stop = Future()
    retiring = []
    hosted = [n for n in nodes if getattr(n, 'stop_future', None) is not None]
    ending = [n for n in hosted if getattr(n, 'finite_run', False)]
    recorders = [n for n in hosted if getattr(n, 'records_run', False)]

    def _stand_down():
        # A plant that ends its run as planned: the process's nodes stop watching for
        # samples and references (no watchdog may mistake the end for a fault: the
        # other side of a pair sees its reference stop a moment before its own plant
        # ends).  Called from the plant's finish(), in its thread.
        for other in hosted:
            other.run_ended = True

    for n in ending:
        n.planned_end = _stand_down

    def _check(node):
        if stop.done():
            return
        if node in recorders:
            stop.set_result(True)
        elif getattr(node, 'exit_code', 0) or node not in ending:
            stop.set_result(True)
        elif recorders:
            retiring.append(node)
            if all(n.stop_future.done() for n in ending):
                for rec in recorders:
                    finished = getattr(rec, 'sources_finished', None)
                    if finished is not None:
                        finished()
        elif all(n.stop_future.done() for n in ending):
            stop.set_result(True)
    for n in hosted:
        n.stop_future.add_done_callback(lambda _, n=n: _check(n))
    return stop, retiring


def _retire(executor, nodes, node):
    """Take a finished node out of a running process; return its exit code."""
    for other in nodes:
        leaving = getattr(other, 'node_leaving', None)
        if leaving is not None and other is not node:
            leaving(node)
    executor.remove_node(node)
    nodes.remove(node)
    path = sample_bus.current()
    if path is not None:
        path.forget(node)
    closer = getattr(node, 'close', None)
    if closer is not None:
        closer()
    code = getattr(node, 'exit_code', 0)
    node.destroy_node()
    return code


def _wrap_entities(path, node):
    """Run the callbacks rclpy created without create_* (lifecycle services) on the loop."""
    for srv in node.services:
        srv.callback = path.loop.wrap(srv.callback, 2)


def spin_nodes(factories, prog, argv, opts):
    """
    Host nodes in one process on a sample path until the run ends (_end_rule).

    ``factories``: [(factory, namespace or None, kind)].  The process's DDS
    participant ignores its own endpoints (sample_path/dds_profile.py), the nodes
    exchange their messages by hand-over (sample_path/bus.py), and every callback
    runs on the loop thread (sample_path/loop_thread.py); this thread spins the
    EventsExecutor, which only hands DDS deliveries, timers and services over to it.
    A node "finishes" when its ``stop_future`` is done (a plant after its duration,
    the recorder after its idle time); SIGINT / SIGTERM end the process cleanly.  The
    loop thread stops first (no sample runs while nodes are taken down), then every
    node is closed and destroyed; the exit code is the first non-zero ``exit_code``.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor

    from ..core.params import ParameterError
    from rclpy.exceptions import ParameterException as RclpyParameterException
    from .ros_args import rcl_error_line
    from .sample_path import dds_profile
    previous = os.environ.get(dds_profile.ENV)
    try:
        profile, profile_note = dds_profile.install()
    except (OSError, ValueError) as exc:
        profile, profile_note = None, f'no in-process hand-over: {exc}'
    try:
        rclpy.init(args=argv)
    except RuntimeError as exc:     # RCLError: rcl refused what parse_cli let through
        dds_profile.restore(profile, previous)
        print(f'{prog}: error: {rcl_error_line(exc)}', file=sys.stderr, flush=True)
        return 2
    failed = []
    path = sample_bus.SamplePath(intra=profile is not None, priority=opts.rt_priority,
                                 on_error=failed.append)
    sample_bus.install(path)
    nodes = path.nodes
    code = 0
    executor = None
    try:
        for factory, namespace, kind in factories:
            nodes.append(factory(namespace=namespace) if namespace else factory())
            if profile is not None:     # the participant exists: the profile was read
                dds_profile.restore(profile, previous)
                profile = None
            warn_unknown_overrides(nodes[-1], argv, kind)
        for node in nodes:          # a node that drives its siblings (rig_clock) finds them
            attach = getattr(node, 'attach', None)
            if attach is not None:
                attach(nodes)
            _wrap_entities(path, node)
            path.adopt(node)
        share_time_source(nodes)
        if nodes and nodes[0].get_parameter('use_sim_time').value:
            path.time_sources.append(nodes[0]._time_source)
        if any(getattr(n, 'lockstep', True) is False for n in nodes):
            path.enable_outbox()
        executor = path.executor = EventsExecutor()
        for node in nodes:
            executor.add_node(node)
        stop, retiring = _end_rule(nodes)
        log = nodes[0].get_logger()
        log.info(f'{prog}: {profile_note}')
        for line in process_setup(opts):
            log.info(f'{prog}: {line}')
        sweep_until = 0.0
        if any(getattr(n, 'runs_sample_clock', False) for n in nodes):
            path.loop.start()
            for node in nodes:
                beside = getattr(node, 'beside_a_loop_thread', None)
                if beside is not None:
                    beside()
            for line in path.loop.notes:
                log.info(f'{prog}: {line}')
        elif opts.rt_priority:
            log.info(f'{prog}: {main_thread_priority(opts.rt_priority)}')
            sweep_until = time.monotonic() + 5.0      # threads started from the FIFO one
        # EventsExecutor.spin() (rclpy 7.1 wheels) never returns and holds the GIL;
        # spinning with a timeout behaves: callbacks run, signals and stop_future end it.
        profile_env = os.environ.get('PNEUMATIC_NODE_PROFILE')
        if profile_env:
            import cProfile
            prof = cProfile.Profile()
            prof.enable()
        cpu0 = time.process_time()
        last_refresh = 0.0
        try:
            while rclpy.ok() and not stop.done() and not failed:
                executor.spin_once(timeout_sec=0.05)
                now = time.monotonic()
                if now - last_refresh > 0.2:
                    last_refresh = now
                    path.refresh_counts()
                    if now < sweep_until:
                        demote_other_threads()
                while retiring:
                    code = code or path.loop.call(_retire, executor, nodes, retiring.pop())
            if failed:
                raise failed[0]
        finally:
            if profile_env:
                prof.disable()
                prof.dump_stats(f'{profile_env}.{prog}.{os.getpid()}.prof')
            if profile_env or os.environ.get('PNEUMATIC_NODE_CPU') == '1':
                print(f'{prog}: spin cpu {time.process_time() - cpu0:.3f} s',
                      file=sys.stderr, flush=True)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ParameterError, ValueError, RclpyParameterException) as exc:
        print(f'{prog}: error: {exc}', file=sys.stderr)
        code = 2
    except Exception:  # noqa: B902 - a callback racing a signal's shutdown of the context
        if rclpy.ok():
            raise
    finally:
        # Cleanup (the recorder closing its bag) must not be cut short by a second signal
        # (a Ctrl-C reaches the process group and the launcher stops every node as well).
        import signal
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)
        dds_profile.restore(profile, previous)
        # No sample runs while the nodes are taken down: the loop thread goes first.
        path.close()
        # The executor goes next, while its nodes and the context exist: freed after
        # rclpy.try_shutdown (when this frame ends) it crashed the process (SIGSEGV) now
        # and then when stopped soon after start-up.
        if executor is not None:
            for node in list(executor.get_nodes()):
                executor.remove_node(node)
            executor.shutdown()
            del executor
        # Every node closes before any is destroyed, the recorder last: what the others
        # publish while closing is in the bag, and it still reads their parameters.
        for node in sorted(nodes, key=lambda n: getattr(n, 'records_run', False)):
            closer = getattr(node, 'close', None)
            if closer is not None:
                closer()
            code = code or getattr(node, 'exit_code', 0)
        for node in nodes:
            node.destroy_node()
        sample_bus.install(None)
        rclpy.try_shutdown()
        if failed and not code:
            code = 1
    return code
