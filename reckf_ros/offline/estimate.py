"""``estimate BAG...``: the estimators over recorded drives that need no ground truth.

::

    estimate BAG... [--params FILE] [--out DIR] [--workers N] [--scheduler ADDRESS]
                    [--plots]

For a real vehicle's logs (``/work/shared/spec/interface.md``, 'estimate').
A BAG is a rosbag2 directory, or a directory searched (recursively) for them.
Each bag goes through the one offline path, :class:`reckf_ros.offline.replay.Replay`
(the nodes' :class:`~reckf_ros.nodes.conversions.MessageFeeder` and estimator
objects; the inputs decoded straight from CDR by :mod:`reckf_ros.offline.cdr`),
starting from the params file's own initial values (not the evaluation
protocol): ``--params FILE``, else the bag's ``params.yaml``, else the
defaults. It writes ``DIR/<bag name>/`` (default ``DIR`` = ``estimates``):

- a rosbag2 bag in the input's storage (sqlite3 or mcap) with ``/mass``,
  ``/mass/stddev``, ``/cg/front_axle_distance``,
  ``/cg/front_axle_distance/stddev``, ``/cg/rear_axle_distance``,
  ``/cg/height``, ``/cg/height/stddev``
  (std_msgs/Float64, one each per IMU sample as the nodes publish them, log
  time = that IMU message's stamp) and ``/diagnostics`` (both estimators'
  status, once per second of bag time and at the end);
- ``estimates.csv``: one row per IMU sample, ``t`` (the IMU stamp, s),
  ``mass_kg``, ``mass_stddev_kg``, ``front_axle_distance_m``,
  ``front_axle_distance_stddev_m``, ``cg_height_m``, ``cg_height_stddev_m``;
  ``nan`` where an
  estimator gave nothing for the sample (the CG before its first mass);
  floats written with ``repr`` (they read back bit for bit);
- with ``--plots``, the figures of :func:`reckf_ros.offline.plots.write_figures`
  (these keep the run's traces in memory; without ``--plots`` the outputs
  are streamed in chunks of :data:`~reckf_ros.offline.estimate_writers.CHUNK`
  samples by its :class:`~reckf_ros.offline.estimate_writers.Recorder`, and
  memory stays flat).

and ``DIR/summary.json`` (bags sorted by path; nothing in it depends on the
worker count or the order of completion, so it is byte-identical across
runs), and a table on the terminal. A bag that cannot be used (not a bag,
corrupt, missing input topics, no IMU message) gets its ``error`` sentence,
and no output directory; the others go on. Exit code 0 when every bag was
estimated, 1 when some had an error, 2 for a usage error.

Parallel: ``--workers N`` processes on this machine (default: the cores);
``--scheduler ADDRESS`` sends each bag as one task to a running Dask
distributed cluster (:mod:`reckf_ros.offline.fleet`; ``pip install .[fleet]``; the
workers must see the bag and output paths). A progress bar over bags (and
over messages when one bag runs in this process) on a terminal; plain
lines otherwise.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Optional, Sequence

from . import cdr
from .estimate_writers import CSV_COLUMNS, OUTPUT_TOPICS, OutputBag, Recorder
from .protocol import EvaluateError, build_params, cli_parser
from .replay import DEFAULT_ROUTES, TOPICS, Replay

SUMMARY_KEYS = ('bag', 'imu_samples', 'seconds', 'mass_final_kg', 'mass_final_stddev_kg',
                'front_axle_distance_final_m', 'cg_height_final_m', 'rejected_inputs', 'error')
DEFAULT_OUT = 'estimates'

__all__ = ['BagError', 'BagJob', 'CSV_COLUMNS', 'OUTPUT_TOPICS', 'SUMMARY_KEYS', 'estimate_bag',
           'find_bags', 'format_table', 'main', 'output_names', 'run_jobs', 'summary_json']


class BagError(Exception):
    """A bag that cannot be estimated; the message is the summary's ``error``."""


# ------------------------------------------------------------------ finding bags
def is_bag(path: Path) -> bool:
    return (path / 'metadata.yaml').is_file()


def find_bags(paths: Iterable) -> list[Path]:
    """Every bag directory named or under a named directory, sorted, each once.

    A named path that is neither (missing, or a directory without bags) is
    kept as it is: its summary row gets the error.
    """
    found = []
    for p in map(Path, paths):
        if is_bag(p) or not p.is_dir():
            found.append(p)
            continue
        inside = []
        for root, dirs, _files in os.walk(p):
            dirs.sort()
            if is_bag(Path(root)):
                inside.append(Path(root))
                dirs[:] = []                  # a bag's subdirectories are not bags
        found.extend(inside if inside else [p])
    out, seen = [], set()
    for p in sorted(found, key=lambda q: str(q)):
        key = os.path.normpath(os.path.abspath(p))
        if key not in seen:
            seen.add(key)
            out.append(p)
    return out


def output_names(bags: Sequence[Path]) -> list[str]:
    """``<bag name>`` per bag; bags of the same name get their parents' names prefixed."""
    def name(p: Path, depth: int) -> str:
        parts = Path(os.path.normpath(os.path.abspath(p))).parts[1:]
        return '_'.join(parts[-depth:]) if parts else 'bag'
    depth = {i: 1 for i in range(len(bags))}
    while True:
        names = [name(b, depth[i]) for i, b in enumerate(bags)]
        clash = {n for n in names if names.count(n) > 1}
        if not clash:
            return names
        grew = False
        for i, n in enumerate(names):
            if n in clash and depth[i] < len(Path(os.path.abspath(bags[i])).parts) - 1:
                depth[i] += 1
                grew = True
        if not grew:
            return [f'{n}_{i}' if n in clash else n for i, n in enumerate(names)]


# ---------------------------------------------------------------------- one bag
@dataclass(frozen=True)
class BagJob:
    """One bag's work, picklable (processes, Dask)."""

    bag: str
    out_dir: str               # DIR/<bag name>
    params_file: Optional[str] = None
    plots: bool = False
    progress: bool = False


def _storage(bag: Path) -> str:
    import yaml
    loader = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)   # libyaml when installed
    try:
        meta = yaml.load((bag / 'metadata.yaml').read_text(encoding='utf-8'), Loader=loader)
        ident = meta['rosbag2_bagfile_information']['storage_identifier']
    except Exception as err:   # noqa: BLE001 - reported as the bag's error
        raise BagError(f'cannot read {bag}/metadata.yaml: {_reason(err)}') from None
    if ident not in ('sqlite3', 'mcap'):
        raise BagError(f'{bag}: storage {ident!r} is not supported (sqlite3 or mcap)')
    return ident


def _reason(err: BaseException) -> str:
    text = str(err).strip().splitlines()
    return f'{type(err).__name__}: {text[0]}' if text else type(err).__name__


def _open_checked(bag: Path):
    """(open rosbags Reader, {topic: count}, seconds) of the bag; BagError when it
    cannot be read or inputs are missing. The caller closes the reader (the
    replay reads the messages from it: one metadata parse per bag)."""
    from rosbags.rosbag2 import Reader
    try:
        reader = Reader(bag)
        reader.open()
    except Exception as err:   # noqa: BLE001 - a corrupt or unreadable bag
        raise BagError(f'cannot read {bag}: {_reason(err)}') from None
    try:
        types, counts, seconds = _check_topics(reader, bag)
    except BaseException:
        reader.close()
        raise
    return reader, counts, seconds


def _check_topics(reader, bag: Path) -> tuple[dict, dict, float]:
    """({topic: type}, {topic: count}, seconds) of the open bag; BagError when
    inputs are missing."""
    try:
        types = {c.topic: c.msgtype for c in reader.connections}
        counts: dict[str, int] = {}
        for c in reader.connections:
            counts[c.topic] = counts.get(c.topic, 0) + c.msgcount
        # rosbags' end_time is one ns after the last message
        seconds = ((reader.end_time - 1 - reader.start_time) * 1e-9
                   if reader.message_count else 0.0)
    except Exception as err:   # noqa: BLE001 - a corrupt or unreadable bag
        raise BagError(f'cannot read {bag}: {_reason(err)}') from None
    routed = {t for t in types if t in DEFAULT_ROUTES}
    missing = []
    if '/imu' not in routed:
        missing.append('/imu')
    if '/joint_states' not in routed:
        missing += [t for t in ('/wheel_torque', '/wheel_speed') if t not in routed]
    if missing:
        raise BagError(f'{bag} lacks the input topic{"s" if len(missing) > 1 else ""} '
                       f'{", ".join(missing)}')
    if counts.get('/imu', 0) == 0:
        raise BagError(f'{bag} has no IMU message on /imu: nothing to estimate')
    return types, counts, seconds


def estimate_bag(job: BagJob) -> dict:
    """Run one bag; its summary row (the ``error`` sentence when it failed)."""
    bag = Path(job.bag)
    row: dict[str, Any] = dict.fromkeys(SUMMARY_KEYS)
    row['bag'] = job.bag
    out = Path(job.out_dir)
    tmp = out.parent / f'.{out.name}.partial'
    try:
        if not bag.exists():
            raise BagError(f'{bag} does not exist')
        if not is_bag(bag):
            raise BagError(f'{bag} is not a rosbag2 directory (no metadata.yaml) '
                           f'and has none inside')
        storage = _storage(bag)
        reader, counts, seconds = _open_checked(bag)
        try:
            params_file = job.params_file or (bag / 'params.yaml')
            if not Path(params_file).is_file():
                if job.params_file:
                    raise BagError(f'params file {params_file} not found')
                params_file = None                     # the defaults
            try:
                mass_p, cg_p = build_params(params_file, protocol=False)
            except EvaluateError as err:
                raise BagError(str(err)) from None
            if tmp.exists():
                shutil.rmtree(tmp)
            tmp.mkdir(parents=True)
            result = _run(bag, tmp / out.name, mass_p, cg_p, counts, job, reader, storage)
        finally:
            reader.close()
        if out.exists():
            shutil.rmtree(out)
        (tmp / out.name).rename(out)
        shutil.rmtree(tmp, ignore_errors=True)
    except BagError as err:
        shutil.rmtree(tmp, ignore_errors=True)
        row['error'] = str(err)
        return row
    except Exception as err:   # noqa: BLE001 - one bag's failure must not stop the others
        shutil.rmtree(tmp, ignore_errors=True)
        row['error'] = f'estimating {bag} failed: {_reason(err)}'
        return row
    r = result
    m, c = r.mass_estimator, r.cg_estimator
    row.update(imu_samples=r.imu_samples, seconds=round(seconds, 9),
               mass_final_kg=m.estimate, mass_final_stddev_kg=m.stddev,
               front_axle_distance_final_m=c.estimate if c.mass is not None else None,
               cg_height_final_m=c.height if c.mass is not None else None,
               rejected_inputs=int(sum(m.rejected.values()) + sum(c.rejected.values())))
    return row


def _run(bag: Path, out: Path, mass_p, cg_p, counts, job: BagJob, reader, storage: str):
    """Stream the bag (from its open ``reader``) through one Replay into the outputs
    at ``out``, in ``storage``; the ReplayResult."""
    from .bag_io import read_decoded
    out_bag = OutputBag(out, storage)
    replay_ref: list = []
    rec = Recorder(out / 'estimates.csv', out_bag, lambda: replay_ref[0])
    replay = Replay(mass_p, cg_p, record_inputs=job.plots, keep_traces=job.plots,
                    on_imu=rec.on_imu)
    replay_ref.append(replay)
    feed = replay.feed
    messages = read_decoded(bag, topics=list(TOPICS), reader=reader)
    bar = None
    if job.progress:
        from tqdm import tqdm
        total = sum(n for t, n in counts.items() if t in set(TOPICS))
        bar = tqdm(total=total, desc=bag.name, unit='msg', file=sys.stderr, leave=False,
                   mininterval=0.5)
    n = 0
    try:
        for topic, _msgtype, t_ns, msg in messages:
            feed(topic, t_ns, msg)
            n += 1
            if bar is not None and n % 4096 == 0:
                bar.update(4096)
    except cdr.CdrError as err:
        raise BagError(f'{bag}: a message cannot be decoded ({err})') from None
    finally:
        if bar is not None:
            bar.update(n % 4096)
            bar.close()
        rec.close(final_diagnostics=True)
        out_bag.close()
    result = replay.finish()
    if job.plots:
        from .plots import write_figures
        write_figures({result.algorithm: result}, out, name=out.name)
    return result


# -------------------------------------------------------------------- many bags
def run_jobs(jobs: Sequence[BagJob], workers: int = 1, scheduler: Optional[str] = None,
             on_done: Optional[Callable[[dict], None]] = None) -> list[dict]:
    """Every job's summary row, in the jobs' order, whatever order they finish in."""
    rows: dict[int, dict] = {}

    def done(i, row):
        rows[i] = row
        if on_done:
            on_done(row)

    if scheduler:
        from .fleet import run_on_cluster
        run_on_cluster(scheduler, estimate_bag, jobs, done)
    elif workers <= 1 or len(jobs) <= 1:
        for i, job in enumerate(jobs):
            done(i, estimate_bag(job))
    else:
        from concurrent.futures import ProcessPoolExecutor, as_completed
        import multiprocessing
        # fork on Linux: a worker starts with the imports done (spawn costs ~1 s
        # of imports per worker on this machine); no thread runs yet here
        ctx = multiprocessing.get_context('fork' if sys.platform.startswith('linux') else 'spawn')
        with ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=ctx) as pool:
            futures = {pool.submit(estimate_bag, job): i for i, job in enumerate(jobs)}
            for fut in as_completed(futures):
                done(futures[fut], fut.result())
    return [rows[i] for i in range(len(jobs))]


def summary_json(rows: Sequence[dict]) -> str:
    """``summary.json``'s text: bags sorted by path, the spec's keys in its order."""
    ordered = sorted(rows, key=lambda r: r['bag'])
    doc = {'bags': [{k: r.get(k) for k in SUMMARY_KEYS} for r in ordered]}
    return json.dumps(doc, indent=2, allow_nan=False, default=_json_default) + '\n'


def _json_default(value):
    raise TypeError(f'not JSON: {value!r}')


def _clean(value):
    """Non-finite floats become null (JSON has none)."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def format_table(rows: Sequence[dict]) -> str:
    """One line per bag: samples, duration, final estimates, refused inputs, or the error."""
    head = f'{"bag":<28}{"IMU":>9}{"s":>9}{"mass [kg]":>20}{"a [m]":>9}{"h [m]":>8}{"refused":>9}'
    lines = [head, '-' * len(head)]

    def f(v, spec):
        return 'n/a' if v is None else format(v, spec)
    for r in sorted(rows, key=lambda r: r['bag']):
        name = Path(r['bag']).name or r['bag']
        if r['error']:
            lines.append(f'{name:<28}  error: {r["error"]}')
            continue
        mass = f'{r["mass_final_kg"]:.1f} ± {r["mass_final_stddev_kg"]:.1f}'
        lines.append(f'{name:<28}{r["imu_samples"]:>9}{r["seconds"]:>9.1f}{mass:>20}'
                     f'{f(r["front_axle_distance_final_m"], ".3f"):>9}'
                     f'{f(r["cg_height_final_m"], ".3f"):>8}{r["rejected_inputs"]:>9}')
    ok = sum(1 for r in rows if not r['error'])
    lines.append(f'{ok} of {len(rows)} bags estimated')
    return '\n'.join(lines)


def build_parser() -> argparse.ArgumentParser:
    p = cli_parser('estimate',
                   'Run the mass and CG estimators offline over recorded rosbag2 bags (no '
                   'ground truth needed) and write the estimates: a bag of the estimate '
                   'topics, estimates.csv per bag, summary.json.',
                   'ROS 2 params file (mass_node/cg_node sections) for every bag '
                   '(default: each bag\'s params.yaml, else the defaults)')
    p.add_argument('bags', nargs='+', metavar='BAG',
                   help='rosbag2 directory, or a directory searched for them')
    p.add_argument('--out', metavar='DIR', default=DEFAULT_OUT,
                   help=f'output directory (default: {DEFAULT_OUT})')
    p.add_argument('--workers', metavar='N', type=int, default=os.cpu_count() or 1,
                   help='bags run in parallel in N processes (default: the cores, '
                        f'{os.cpu_count() or 1} here)')
    p.add_argument('--scheduler', metavar='ADDRESS',
                   help='send the bags to a running Dask distributed cluster at ADDRESS '
                        '(e.g. tcp://10.0.0.5:8786; needs pip install .[fleet])')
    p.add_argument('--plots', action='store_true',
                   help='also write the figures into each bag\'s output directory')
    return p


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.workers < 1:
        parser.error('--workers must be >= 1')
    if args.params and not Path(args.params).is_file():
        parser.error(f'params file {args.params} not found')
    if args.params:
        try:
            build_params(args.params, protocol=False)
        except EvaluateError as err:
            parser.error(str(err))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    bags = find_bags(args.bags)
    names = output_names(bags)
    tty = sys.stderr.isatty()
    in_process = args.scheduler is None and (args.workers <= 1 or len(bags) <= 1)
    jobs = [BagJob(str(b), str(out / n), args.params, args.plots,
                   progress=tty and in_process) for b, n in zip(bags, names)]
    bar = None
    if tty and len(jobs) > 1:
        from tqdm import tqdm
        bar = tqdm(total=len(jobs), desc='bags', unit='bag', file=sys.stderr)
    count = [0]
    started = time.monotonic()

    def on_done(row):
        count[0] += 1
        state = f'error: {row["error"]}' if row['error'] else (
            f'{row["imu_samples"]} IMU samples, mass {row["mass_final_kg"]:.1f} kg')
        if bar is not None:
            bar.update(1)
            bar.set_postfix_str(Path(row['bag']).name)
        else:
            print(f'estimate: [{count[0]}/{len(jobs)}] {row["bag"]}: {state}',
                  file=sys.stderr, flush=True)

    try:
        rows = run_jobs(jobs, args.workers, args.scheduler, on_done)
    except ImportError as err:
        parser.error(f'--scheduler needs Dask distributed (pip install .[fleet]): {err}')
    except (OSError, TimeoutError) as err:
        parser.error(f'--scheduler {args.scheduler}: cannot reach the cluster ({err})')
    finally:
        if bar is not None:
            bar.close()
    rows = [{k: _clean(v) for k, v in r.items()} for r in rows]
    (out / 'summary.json').write_text(summary_json(rows), encoding='utf-8')
    print(format_table(rows))
    print(f'outputs in {out}/ (summary.json), {time.monotonic() - started:.1f} s')
    return 1 if any(r['error'] for r in rows) else 0


if __name__ == '__main__':
    sys.exit(main())
