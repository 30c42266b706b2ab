"""
The pair split by side (pneumatic_graph --side): derived from the Loop, nothing lost.

Each side's parts come from core.loop.wiring.Loop.parts_on (its namespace; the shared
coordinator with the clock owner's side); the sides partition the loop for every
composition; only the clock owner's side runs the recorder; --peer sets DDS for a
run across hosts without overriding what the environment already says.
"""

from pneumatic_pwm_ctrl.core.loop.wiring import position_loop, teleop_pair
from pneumatic_pwm_ctrl.launcher import cli, plan
import pytest


@pytest.mark.parametrize('modes', [3, 7])
def test_sides_partition_the_pair(modes):
    loop = teleop_pair(modes)
    assert loop.sides == ('master', 'slave')
    master, slave = loop.parts_on('master'), loop.parts_on('slave')
    assert {p.fqn for p in master} | {p.fqn for p in slave} == {p.fqn for p in loop.parts}
    assert not {p.fqn for p in master} & {p.fqn for p in slave}
    assert all(p.namespace == '/slave' for p in slave)
    assert loop.part('teleop_coordinator') in master
    assert loop.plants[0] in master       # the clock owner
    assert loop.parts_on('all') == list(loop.parts)


def test_unknown_side_is_one_clear_error():
    with pytest.raises(ValueError, match="no side 'left'"):
        teleop_pair().parts_on('left')
    assert position_loop().sides == ('actuator',)


@pytest.mark.parametrize('composition', [c for c in plan.COMPOSITIONS if c != 'all'])
def test_processes_by_side(composition):
    loop = teleop_pair()
    args = (loop, composition, ['/tmp/p.yaml'], '/tmp/bag', None, True)
    every = plan.processes(*args)
    by_side = {s: plan.processes(*args, side=s) for s in loop.sides}
    hosted = {s: {f for p in procs for f in p.fqns} for s, procs in by_side.items()}
    assert hosted['master'] | hosted['slave'] == {f for p in every for f in p.fqns}
    assert plan.RECORDER in hosted['master'] and plan.RECORDER not in hosted['slave']
    assert hosted['slave'] == {p.fqn for p in loop.parts_on('slave')}
    assert sum(p.is_recorder for p in by_side['master']) == 1


def test_composition_all_is_refused_per_side_and_on_real_valves():
    """'all' (loop and recorder in one process) is one host's simulated run only."""
    loop = teleop_pair()
    args = (loop, 'all', ['/tmp/p.yaml'], '/tmp/bag', None, True)
    (proc,) = plan.processes(*args)
    assert proc.has_plant and proc.is_recorder
    assert plan.RECORDER in proc.fqns
    with pytest.raises(ValueError, match='single with --side'):
        plan.processes(*args, side='master')


def test_peer_sets_dds_for_a_network_run():
    env = cli.network_env({'PATH': '/bin'}, ['10.0.0.2'])
    assert env['ROS_STATIC_PEERS'] == '10.0.0.2'
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert env['FASTDDS_BUILTIN_TRANSPORTS'] == 'UDPv4'
    two = cli.network_env({}, ['a', 'b'])
    assert two['ROS_STATIC_PEERS'] == 'a;b'
    kept = cli.network_env({'FASTDDS_BUILTIN_TRANSPORTS': 'DEFAULT'}, ['a'])
    assert kept['FASTDDS_BUILTIN_TRANSPORTS'] == 'DEFAULT'
    assert cli.network_env({'PATH': '/bin'}, []) == {'PATH': '/bin'}


def test_cli_side_print(capsys, tmp_path):
    bag = str(tmp_path / 'bag')
    assert cli.main(['pair', '--side', 'slave', '--peer', '10.0.0.1', '--print',
                     '--from-source', '--bag', bag]) == 0
    out = capsys.readouterr().out
    lines = [ln for ln in out.splitlines() if ln.startswith('python ')]
    assert lines and all('/master/' not in ln and 'bag_recorder' not in ln for ln in lines)
    assert cli.main(['pair', '--side', 'master', '--print', '--from-source',
                     '--bag', bag]) == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith('python ')]
    assert any('bag_recorder' in ln for ln in lines)
    assert any('/teleop_coordinator' in ln for ln in lines)
    assert cli.main(['pair', '--side', 'left', '--print', '--bag', bag]) == 2
    assert "no side 'left'" in capsys.readouterr().err
