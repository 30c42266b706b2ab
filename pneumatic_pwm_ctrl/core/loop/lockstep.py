"""
The lockstep protocol of the plants, without ROS (MODEL.md s.12).

Every node runs on sample time t_k = k T_s.  One plant, the clock owner, publishes
/clock t_k and its sensors; a follower publishes its sensors when /clock t_k arrives.
A plant steps ``command(t_k, valves); advance(t_{k+1}, f)`` once it holds the
valve_command of sample k (and the external force of sample k when it waits for
one); a follower then reports lockstep_ready t_{k+1}.  The owner publishes /clock
t_{k+1} only when it has stepped and every peer reported t_{k+1}.

:class:`LockstepPlant` is one plant's side of it: events in (``on_valves``,
``on_force``, ``on_clock``, ``on_peer_ready``, ``start``), actions out through a
*port* the node implements: ``step(k, valves, f_ext)``, ``publish_sensors(k)``,
``publish_clock(k)``, ``publish_ready(k)``, ``finish()``, and optionally
``should_yield()`` / ``defer(fn)``.

An event may come while the plant publishes: in one process the whole chain of a
sample runs inside ``publish_sensors`` (a hand-over is a call), so the valve command
of sample k reaches ``on_valves`` before ``publish_sensors(k)`` returns, and the plant
steps then.  The next sample is never published from inside a publish (the stack
would grow by a sample each sample): a publish asked for while one runs is taken by
the running one's loop when it returns.  That loop runs sample after sample while
every input is in the process; when the port's ``should_yield()`` says so, it hands
the rest to ``port.defer(fn)`` (the loop thread runs it after what else waits), so a
process that runs a whole lockstep run by itself still answers between samples.

*Observers* (the bag recorder in another process) are not in the chain, and in one
process the chain runs far faster than DDS carries it to them: an observer reports
the sample it has taken (``on_observed``), the owner publishes /clock t_k only while
no observer is more than ``window`` samples behind, and every plant finishes only
once each observer has taken its last sample, so nothing of a lockstep run falls out
of a DDS history (KEEP_LAST 1000) or is lost with an ending process.
``drop_observer`` stops waiting for one (a recorder that went away).

The windows a
protocol stamp must fall in (a stray ``ros2 topic pub`` on /clock or lockstep_ready
must not let the owner step past a peer) come from :meth:`peer_window` and
:meth:`clock_window`; core.safety.guard.protocol_sample checks them.
"""

from collections import deque
from typing import Sequence


class LockstepPlant:
    """
    One plant's lockstep state: sample counter, queued commands and forces, peers.

    ``owner``: this plant publishes /clock; ``peers``: the other plants' namespaces the
    owner waits for; ``wait_force``: step only with the external force of the sample;
    ``n_total``: stop after this many samples (None: run until stopped).
    """

    def __init__(self, port, owner=False, peers=(), wait_force=False, n_total=None,
                 observers=(), window=400):
        self.port = port
        self.owner = owner
        self.peers = tuple(peers) if owner else ()
        self.wait_force = wait_force
        self.n_total = n_total
        self.k = 0                  # the plant is at t_k
        self.published = -1         # the last sample whose sensors went out
        self.valves = deque()       # valve commands in arrival order (one per sample)
        self.forces = {}            # sample index -> external force
        self.f_ext = 0.0            # latest force when not waiting for one per sample
        self.peer_ready = {p: 0 for p in self.peers}
        self.pending_clock = None   # follower: /clock that came before it had stepped
        self.done = False
        self._publishing = False    # inside _publish's loop
        self._next = None           # a sample asked for while publishing
        self._deferred = None       # a sample handed to port.defer, not yet published
        self._should_yield = getattr(port, 'should_yield', None)
        self.observed = {o: -1 for o in observers}   # observer -> the last sample it took
        self.window = window
        self._finishing = False     # the run's samples are done; waiting for observers

    # --- windows for the protocol stamps --------------------------------------------
    def peer_window(self, peer: str) -> tuple:
        """Return (low, high) sample of a peer's lockstep_ready: never back, at most +1."""
        return self.peer_ready[peer], self.published + 1

    def clock_window(self) -> tuple:
        """Return (low, high) sample of /clock a follower may see: at most its own + 1."""
        return 0, self.k + 1

    # --- events ---------------------------------------------------------------------
    def start(self) -> None:
        """Owner: publish /clock and the sensors of sample 0."""
        if self.owner:
            self._publish(0)

    def on_valves(self, valves: Sequence[int]) -> None:
        """Take the next valve command (it answers the oldest unanswered sample)."""
        self.valves.append(valves)
        self._try_step()

    def on_force(self, k: int, f: float) -> None:
        """Take the external force of sample k (N)."""
        if self.wait_force:
            self.forces[k] = f
            self._try_step()
        else:
            self.f_ext = f

    def on_peer_ready(self, peer: str, k: int) -> None:
        """Owner: peer reached sample k."""
        self.peer_ready[peer] = k
        self._try_clock()

    def on_observed(self, name: str, k: int) -> None:
        """Take an observer's report: it took every message up to sample k."""
        if name in self.observed and k > self.observed[name]:
            self.observed[name] = k
            self._resume()

    def drop_observer(self, name: str) -> bool:
        """Stop waiting for an observer; return True if it was waited for."""
        if self.observed.pop(name, None) is None:
            return False
        self._resume()
        return True

    def waiting_for(self) -> list:
        """Return the observers the protocol waits for now ([] when it does not)."""
        if self._finishing:
            last = self.n_total - 1
            return [o for o, k in self.observed.items() if k < last]
        if self.owner and self.k > self.published:
            return [o for o, k in self.observed.items() if self.k - k > self.window]
        return []

    def _resume(self):
        if self._finishing:
            if not self.waiting_for():
                self._finish()
        elif self.owner:
            self._try_clock()

    def on_clock(self, k: int) -> None:
        """Follower: /clock t_k arrived."""
        if k == self.k and self.published < k:
            self._publish(k)
        elif k > self.k:
            self.pending_clock = k

    # --- the protocol -----------------------------------------------------------------
    def _try_step(self):
        """Step while the valve command (and force) of the published sample are in."""
        while self.published == self.k and self.valves and not self.done:
            if self.wait_force:
                if self.k not in self.forces:
                    return
                f = self.forces.pop(self.k)
                for old in [i for i in self.forces if i < self.k]:
                    del self.forces[old]
            else:
                f = self.f_ext
            k = self.k
            self.port.step(k, self.valves.popleft(), f)
            self.k = k + 1
            if self.owner:
                self._try_clock()
            else:
                self.port.publish_ready(self.k)
                if self.n_total is not None and self.k >= self.n_total:
                    self._end()
                elif self.pending_clock == self.k:
                    self._publish(self.k)

    def _try_clock(self):
        """Owner: advance /clock once it and every peer stepped to sample k."""
        if self.k <= self.published:
            return
        for peer in self.peers:
            if self.peer_ready[peer] < self.k:
                return
        if self.n_total is not None and self.k >= self.n_total:
            self._end()
            return
        if any(self.k - k > self.window for k in self.observed.values()):
            return                  # an observer is a window behind: on_observed resumes
        self._publish(self.k)

    def _publish(self, k):
        """
        Publish sample k (the owner /clock first, then the sensors); see the module doc.

        ``published`` is k before the sensors go out: a command that comes back during
        the publish (a hand-over in one process) steps the plant at once.
        """
        if self._publishing:
            self._next = k
            return
        if self._deferred is not None:
            return                  # the handed-over continuation publishes it
        self._publishing = True
        try:
            while True:
                self.published = k
                self._next = None
                if self.owner:
                    self.port.publish_clock(k)
                self.port.publish_sensors(k)
                self._try_step()
                k = self._next
                if k is None or self.done:
                    return
                if self._should_yield is not None and self._should_yield():
                    self._deferred = k
                    self.port.defer(self._continue)
                    return
        finally:
            self._publishing = False

    def _continue(self):
        """Publish the sample a yield handed over (one continuation at a time)."""
        k, self._deferred = self._deferred, None
        if k is not None and not self.done and self.published < k:
            self._publish(k)

    def _end(self):
        """End the run: finish once every observer took the last sample."""
        self._finishing = True
        if not self.waiting_for():
            self._finish()

    def _finish(self):
        if self.done:
            return
        self._finishing = False
        self.done = True
        self.port.finish()
