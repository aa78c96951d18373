"""The test harness itself: the cache of simulated bags (test/sim_cache.py),
keyed and made once under a lock, and the ROS domain of each xdist worker."""
import os
import subprocess
import sys
import threading
import time
import uuid

import pytest

import conftest
import sim_cache


def test_each_xdist_worker_of_a_run_has_its_own_domain(monkeypatch):
    """Workers of one run in one domain would hear each other's ``imu``."""
    assert 0 <= int(os.environ['ROS_DOMAIN_ID']) <= 232
    if 'PYTEST_XDIST_WORKER' in os.environ:                    # this run's own worker
        assert os.environ['ROS_DOMAIN_ID'] == str(conftest._domain_id())
    monkeypatch.setenv('PYTEST_XDIST_TESTRUNUID', uuid.uuid4().hex)
    domains = set()
    for k in range(8):
        monkeypatch.setenv('PYTEST_XDIST_WORKER', f'gw{k}')
        domains.add(conftest._domain_id())
    assert len(domains) == 8 and all(0 <= d <= 232 for d in domains)


def test_the_key_covers_every_module_simulate_imports():
    """A reckf_ros module the simulator imports but the key does not hash would
    let a change of it reuse a stale bag."""
    code = ('import sys, reckf_ros.simulate\n'
            'print("\\n".join(sorted(m.__file__ for n, m in list(sys.modules.items())\n'
            '      if n.split(".")[0] == "reckf_ros" and getattr(m, "__file__", None))))')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True, cwd=sim_cache.REPO).stdout.split()
    imported = {str(sim_cache.Path(f).resolve()) for f in out}
    hashed = {str(f.resolve()) for f in sim_cache.source_files()}
    assert imported and imported <= hashed, sorted(imported - hashed)


def test_two_workers_at_once_build_it_once(tmp_path):
    builds = []

    def build(directory):
        builds.append(directory)
        time.sleep(0.3)                   # long enough for the other to find it locked
        (directory / 'bag').write_text('made')

    paths = []
    workers = [threading.Thread(target=lambda: paths.append(
        sim_cache.cached('drive-1', 'v1', build, tmp_path))) for _ in range(2)]
    for w in workers:
        w.start()
    for w in workers:
        w.join()
    assert len(builds) == 1
    assert paths[0] == paths[1] and (paths[0] / 'bag').read_text() == 'made'


def test_a_new_version_is_made_anew_and_the_old_one_removed(tmp_path):
    builds = []

    def build(directory):
        builds.append(directory)
        (directory / 'bag').write_text(str(len(builds)))

    old = sim_cache.cached('drive-1', 'v1', build, tmp_path)
    assert sim_cache.cached('drive-1', 'v1', build, tmp_path) == old and len(builds) == 1
    other = sim_cache.cached('drive-2', 'v1', build, tmp_path)       # other arguments
    new = sim_cache.cached('drive-1', 'v2', build, tmp_path)
    assert len(builds) == 3 and (new / 'bag').read_text() == '3'
    assert not old.exists() and other.exists()


def test_a_failed_build_leaves_nothing(tmp_path):
    def fail(directory):
        (directory / 'half').write_text('')
        raise RuntimeError('simulator failed')

    with pytest.raises(RuntimeError):
        sim_cache.cached('drive-1', 'v1', fail, tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ['.drive-1.lock']


def test_the_key_changes_with_any_source_and_a_missing_one_is_an_error(tmp_path, monkeypatch):
    (tmp_path / 'reckf_ros' / 'sim').mkdir(parents=True)
    for pattern in sim_cache.SOURCES:
        name = pattern.replace('*', 'x')
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text('# a source\n')
    monkeypatch.setattr(sim_cache, 'REPO', tmp_path)
    key = sim_cache.source_key()
    (tmp_path / 'reckf_ros' / 'sim' / 'x.py').write_text('# changed\n')
    assert sim_cache.source_key() != key
    (tmp_path / 'reckf_ros' / 'simulate.py').unlink()
    with pytest.raises(FileNotFoundError, match='simulate.py'):
        sim_cache.source_key()
