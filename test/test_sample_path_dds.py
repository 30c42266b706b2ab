"""
The hand-over over real DDS: two nodes in one process, an outsider in another.

sample_path_probe.py runs a talker and a listener in one process (the package's
spin_nodes) and a plain rclpy outsider publishing on the same topic and listening to
it.  With ``outside_inputs: refuse`` the listener gets every talker message exactly
once, as the talker's own object, on the loop thread, and nothing of the outsider's
(set aside and counted); with ``accept`` it gets the outsider's too, still never a
talker message twice.  Either way the outsider receives the talker's messages over
DDS: the hand-over does not hide the topic from other processes.
"""

import json
import os
import subprocess
import sys

from harness import graph_env, pick_domain_id
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
PROBE = os.path.join(HERE, 'sample_path_probe.py')


def _run(policy, tmp_path):
    env = graph_env(pick_domain_id())
    host_out, out_out = tmp_path / 'host.json', tmp_path / 'outsider.json'
    outsider = subprocess.Popen([sys.executable, PROBE, 'outsider', '--duration', '6',
                                 '--out', str(out_out)], env=env)
    try:
        host = subprocess.run([sys.executable, PROBE, 'host', '--policy', policy,
                               '--duration', '4', '--out', str(host_out)], env=env,
                              timeout=60, capture_output=True, text=True)
        outsider.wait(timeout=30)
    finally:
        if outsider.poll() is None:
            outsider.kill()
            outsider.wait()
    assert host.returncode == 0, host.stderr[-2000:]
    return json.loads(host_out.read_text()), json.loads(out_out.read_text())


@pytest.mark.parametrize('policy', ['refuse', 'accept'])
def test_hand_over_in_process_dds_to_others(policy, tmp_path):
    host, outsider = _run(policy, tmp_path)
    sent = host['talker_sent']
    assert sent > 300
    # Every talker message once, in order, as the talker's own object, in one thread (no
    # sample clock in this process: the executor's).
    assert host['local'] == host['distinct'] == sent
    assert host['in_order'] and host['same_object'] == sent
    assert host['threads'] == ['MainThread']
    # The outsider hears the talker over DDS (the hand-over does not hide the topic).
    assert host['dds_published'] > 0 and outsider['received_from_host'] > 0
    if policy == 'refuse':
        assert host['outside_taken'] == 0
        assert host['set_aside'].get('/probe/joint_states', 0) > 0
    else:
        assert host['outside_taken'] > 0
        assert not host['set_aside']
