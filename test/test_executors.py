"""One executor interface: serial, local processes and a Dask cluster give the same results."""

from pneumatic_pwm_ctrl.analysis.jobs import make_job
from pneumatic_pwm_ctrl.analysis.results import run_jobs
from pneumatic_pwm_ctrl.core.loop.executors import make_executor, ProcessExecutor, SerialExecutor
import pytest


def scaled_sum(item, shared):
    """Return item times the sum of the shared data (a job)."""
    return item * sum(shared['data'])


SHARED = {'data': list(range(100))}
WANT = [i * 4950 for i in range(7)]


def check(ex):
    """Check that run keeps the order, as_completed yields every (index, result) once."""
    assert ex.run(scaled_sum, range(7), SHARED) == WANT
    got = dict(ex.as_completed(scaled_sum, range(7), SHARED))
    assert [got[i] for i in range(7)] == WANT
    # Another shared object with the same keys: its values, not the first one's.
    assert ex.run(scaled_sum, range(3), {'data': [1, 2]}) == [0, 3, 6]


def test_serial_and_process_executors_agree():
    """In-process and a local pool of 2 processes give the same results."""
    assert isinstance(make_executor(1), SerialExecutor)
    with make_executor(2) as ex:
        assert isinstance(ex, ProcessExecutor) and ex.workers == 2
        check(ex)
        check(ex)      # the pool is reused for the same shared object
    check(SerialExecutor())


@pytest.fixture(scope='module')
def dask_client():
    """
    Start a local Dask scheduler with two worker processes (not threads of the test).

    The test environment installs the dask extra (requirements-dev.txt), so this runs on
    every CI run.  The jobs of this module go to the workers by value (they cannot
    import the test module); the package's own job functions go by reference.
    """
    import sys

    import cloudpickle
    distributed = pytest.importorskip('distributed', reason='dask.distributed not installed')
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=None, silence_logs=40)
    client = distributed.Client(cluster)
    pids = client.run(lambda: __import__('os').getpid())
    assert len(pids) == 2 and __import__('os').getpid() not in pids.values()
    yield client
    client.close()
    cluster.close()


def test_dask_executor_on_a_local_cluster(dask_client):
    """The same jobs through dask.distributed (the shared data scattered once)."""
    with make_executor(dask=dask_client) as ex:
        assert ex.workers == 2
        check(ex)


def test_reproduction_pool_runs_on_dask(dask_client):
    """The reproduction's job pool takes the executor: same metrics as in-process."""
    jobs = [make_job(('E1', c, 'default', None, 0), 'E1', c, 0,
                     {'plant': {'integration_step': 1e-4}}) for c in ('MBC7', 'SC3')]
    local, _ = run_jobs(jobs, workers=1, quiet=True)
    with make_executor(dask=dask_client) as ex:
        remote, _ = run_jobs(jobs, quiet=True, executor=ex)
    for c in ('MBC7', 'SC3'):
        assert remote.values('E1', c, 'rms_mm') == local.values('E1', c, 'rms_mm')
        assert remote.values('E1', c, 'tnss_hz') == local.values('E1', c, 'tnss_hz')


def test_identification_on_dask_equals_the_local_one(dask_client, tmp_path, capsys):
    """pneumatic_identify --dask ADDRESS gives the estimates of an in-process run."""
    import json
    from pneumatic_pwm_ctrl.bag.from_run import write_run_bag
    from pneumatic_pwm_ctrl.cli.identify import main as identify_main
    from pneumatic_pwm_ctrl.ident.rigs import run_rig, strip_parameters
    bag = tmp_path / 'id'
    write_run_bag(str(bag), strip_parameters(run_rig({'conductance_2': 4e-9}, duration=15.0)))
    outs = []
    for extra in (['--jobs', '1'], ['--dask', dask_client.scheduler.address]):
        assert identify_main([str(bag), '--out', str(tmp_path / 'rig.yaml'), '--quiet',
                              '--json'] + extra) == 0
        outs.append(json.loads(capsys.readouterr().out)['estimates'])
    assert outs[0] == outs[1]
    assert outs[0]['conductance_2']['value'] == pytest.approx(4e-9, rel=0.05)
