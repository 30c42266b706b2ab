"""
When a process hosting several nodes ends its run (nodes.spin._end_rule).

Fake nodes carry what the rule reads (``stop_future``, ``exit_code``, the class flags
``finite_run`` and ``records_run``); rclpy's Future needs no rclpy.init().
"""

from pneumatic_pwm_ctrl.nodes.spin import _end_rule
import pytest
from rclpy.task import Future


class Fake:
    """A hosted node as the end rule sees it."""

    run_ended = False

    def __init__(self, finite=False, recorder=False, ns='/actuator'):
        self.stop_future = Future()
        self.exit_code = 0
        self.finite_run = finite
        self.records_run = recorder
        self.ns = ns

    def get_namespace(self):
        return self.ns

    def finish(self, code=0):
        """As common.NodeBase.finish: a planned end calls the end rule's hook first."""
        self.exit_code = code
        hook = getattr(self, 'planned_end', None)
        if code == 0 and hook is not None:
            hook()
        self.stop_future.set_result(code)


def test_one_plant_ends_a_loop_process():
    plant, ctrl = Fake(finite=True), Fake()
    stop, retiring = _end_rule([plant, ctrl, object()])
    plant.finish()
    assert stop.done() and retiring == []


def test_two_plants_end_it_together():
    master, slave, operator = Fake(finite=True), Fake(finite=True), Fake()
    stop, _ = _end_rule([master, slave, operator])
    master.finish()
    assert not stop.done()
    slave.finish()
    assert stop.done()


@pytest.mark.parametrize('code', [1, 2])
def test_a_failure_ends_it_at_once(code):
    master, slave = Fake(finite=True), Fake(finite=True)
    stop, _ = _end_rule([master, slave])
    master.finish(code)
    assert stop.done()


def test_a_node_without_an_end_of_its_own_that_finishes_ends_it():
    plant, ctrl = Fake(finite=True), Fake()
    stop, _ = _end_rule([plant, ctrl])
    ctrl.finish()
    assert stop.done()


def test_with_the_recorder_the_plants_retire_and_the_bag_ends_it():
    plant, ctrl, rec = Fake(finite=True), Fake(), Fake(recorder=True)
    stop, retiring = _end_rule([plant, ctrl, rec])
    plant.finish()
    assert not stop.done() and retiring == [plant]
    rec.finish()
    assert stop.done()


def test_a_plant_that_ends_as_planned_stands_the_processs_watchdogs_down():
    """The master plant ends: both sides' controllers stop watching, before its future."""
    master, m_ctrl = Fake(finite=True, ns='/master'), Fake(ns='/master')
    slave, s_ctrl = Fake(finite=True, ns='/slave'), Fake(ns='/slave')
    _end_rule([master, m_ctrl, slave, s_ctrl])
    seen = []
    master.stop_future.add_done_callback(lambda _: seen.append(s_ctrl.run_ended))
    master.finish()
    # the slave's reference stops with the master: its watchdogs must not see that
    assert m_ctrl.run_ended and s_ctrl.run_ended and seen == [True]
    failed, ctrl = Fake(finite=True, ns='/a'), Fake(ns='/a')
    _end_rule([failed, ctrl])
    failed.finish(1)
    assert not ctrl.run_ended          # a failure is not the run's planned end
