"""Simulated bags made once and kept, keyed by what they depend on.

:func:`sim_bag` ``(name, *args)`` is the directory ``simulate --scenario NAME
--out DIR ARGS`` writes. It is kept in ``.cache/sim-bags`` of the repository
(or ``$RECKF_SIM_CACHE``) under a key of the scenario, the arguments (seed,
duration, effects; the defaults live in the hashed sources) and a hash of the
simulator's sources (:data:`SOURCES`): the next test run and every other
pytest-xdist worker reuse it, and any change of the simulator makes it anew.

It is made under an exclusive ``fcntl.flock`` on its key, so two workers that
want it at once make it once (the second waits for the first), into a
temporary directory renamed into place when complete.
"""
from __future__ import annotations

import fcntl
import hashlib
import os
import shutil
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
ROOT = Path(os.environ.get('RECKF_SIM_CACHE', REPO / '.cache' / 'sim-bags'))

#: what a simulated bag depends on: the simulator, the bag writer, the
#: parameter table (params.yaml); test_sim_cache checks it covers every
#: reckf_ros module ``simulate`` imports
SOURCES = ('reckf_ros/__init__.py', 'reckf_ros/simulate.py', 'reckf_ros/sim/*.py',
           'reckf_ros/offline/__init__.py', 'reckf_ros/offline/bag_io.py',
           'reckf_ros/param_table.py', 'reckf_ros/parameters.py')


def source_files() -> list:
    """The files :data:`SOURCES` names; a pattern that matches none is an error
    (a moved module would otherwise leave the key stale)."""
    files = []
    for pattern in SOURCES:
        found = sorted(REPO.glob(pattern))
        if not found:
            raise FileNotFoundError(f'{pattern} matches no file: update sim_cache.SOURCES')
        files += found
    return files


def source_key() -> str:
    """Hash of the simulator's sources, names and contents."""
    h = hashlib.sha256()
    for f in source_files():
        h.update(f.relative_to(REPO).as_posix().encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def cached(stem: str, version: str, build, root: Path = ROOT) -> Path:
    """``root/<stem>-<version>``, made once by ``build(directory)``.

    Under an exclusive lock on ``stem``: a complete entry is returned as it is,
    else ``build`` fills a fresh temporary directory that is then renamed into
    place, and the entries of other versions of ``stem`` are removed.
    """
    root.mkdir(parents=True, exist_ok=True)
    path = root / f'{stem}-{version}'
    with open(root / f'.{stem}.lock', 'w') as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)          # released when the file closes
        if path.is_dir():
            return path
        tmp = Path(tempfile.mkdtemp(dir=root, prefix=f'.making-{stem}-'))
        try:
            build(tmp)
            tmp.rename(path)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        for old in root.glob(f'{stem}-*'):
            if old != path:
                shutil.rmtree(old, ignore_errors=True)
    return path


def sim_bag(name: str, *args: str, root: Path = ROOT) -> Path:
    """The bag directory of ``simulate --scenario name ... args``, from the cache."""
    from reckf_ros.simulate import main

    def build(directory: Path) -> None:
        assert main(['--scenario', name, '--out', str(directory / name), *args]) == 0

    inputs = hashlib.sha256(repr((name, *args)).encode()).hexdigest()[:8]
    return cached(f'{name}-{inputs}', source_key(), build, root) / name
