"""The outputs ``estimate`` writes per bag: ``estimates.csv`` and the estimate bag.

:class:`Recorder` is :class:`~reckf_ros.offline.replay.Replay`'s ``on_imu`` hook: it
keeps each IMU sample's estimates as plain floats and writes them out together
every :data:`CHUNK` samples, as CSV rows (floats with ``repr``: they read back bit
for bit) and as ``std_msgs/Float64`` messages of :data:`OUTPUT_TOPICS` in an
:class:`OutputBag`, with both estimators' ``/diagnostics`` once per
:data:`DIAGNOSTICS_PERIOD` of bag time and at the end.
"""
from __future__ import annotations

import math
from collections import Counter
from pathlib import Path
from typing import Callable, Optional

from . import cdr

CSV_COLUMNS = ('t', 'mass_kg', 'mass_stddev_kg', 'front_axle_distance_m',
               'front_axle_distance_stddev_m', 'cg_height_m', 'cg_height_stddev_m')
FLOAT64 = 'std_msgs/msg/Float64'
DIAGNOSTICS = 'diagnostic_msgs/msg/DiagnosticArray'
#: output topic -> type, in the order written for one IMU sample
OUTPUT_TOPICS = {
    '/mass': FLOAT64,
    '/mass/stddev': FLOAT64,
    '/cg/front_axle_distance': FLOAT64,
    '/cg/front_axle_distance/stddev': FLOAT64,
    '/cg/rear_axle_distance': FLOAT64,
    '/cg/height': FLOAT64,
    '/cg/height/stddev': FLOAT64,
    '/diagnostics': DIAGNOSTICS,
}

CHUNK = 4096                 # IMU samples buffered before the CSV and bag are written
DIAGNOSTICS_PERIOD = 1.0     # s of bag time between two /diagnostics messages


class OutputBag:
    """The estimates as a rosbag2 (rosbags Writer), Float64 bytes made by :mod:`.cdr`."""

    def __init__(self, path: Path, storage: str):
        from rosbags.rosbag2 import StoragePlugin, Writer
        from .bag_io import BAG_VERSION, output_typestore
        self.ts = output_typestore()
        plugin = StoragePlugin.SQLITE3 if storage == 'sqlite3' else StoragePlugin.MCAP
        self.writer = Writer(path, version=BAG_VERSION, storage_plugin=plugin)
        self.writer.open()
        self.conns = {t: self.writer.add_connection(t, ty, typestore=self.ts)
                      for t, ty in OUTPUT_TOPICS.items()}
        self._float_conns = [c for t, c in self.conns.items() if OUTPUT_TOPICS[t] == FLOAT64]

    def write_rows(self, rows) -> None:
        """Rows of (t_ns, (mass, its stddev) or None, (a, its stddev, b, h, its stddev)
        or None): one message per value, in time order."""
        ids = [c.id for c in self._float_conns]
        mass_ids, cg_ids = ids[:2], ids[2:]
        enc = cdr.encode_float64
        out = []                                   # (connection id, t_ns, CDR bytes)
        for t_ns, mass, cg in rows:
            if mass is not None:
                out += [(i, t_ns, enc(v)) for i, v in zip(mass_ids, mass)]
            if cg is not None:
                out += [(i, t_ns, enc(v)) for i, v in zip(cg_ids, cg)]
        if not self._write_many_sqlite(out):
            conns = dict(zip(ids, self._float_conns))
            write = self.writer.write
            for conn_id, t_ns, data in out:
                write(conns[conn_id], t_ns, data)

    _SQL = 'INSERT INTO messages (topic_id, timestamp, data) VALUES(?, ?, ?)'

    def _write_many_sqlite(self, out) -> bool:
        """One ``executemany`` for a chunk (sqlite3 storage), with the bookkeeping
        ``Writer.write`` does per message (counts, first and last stamp); False
        when the rosbags writer does not have the attributes this relies on."""
        w = self.writer
        cursor = getattr(w.storage, 'cursor', None)
        if (not out or cursor is None or type(w.storage).__name__ != 'Sqlite3Writer'
                or not hasattr(w, 'counts') or not hasattr(w, 'min_timestamp')
                or getattr(w.compression_mode, 'name', 'NONE') == 'MESSAGE'):
            return False
        cursor.executemany(self._SQL, out)
        for conn_id, n in Counter(row[0] for row in out).items():
            w.counts[conn_id] += n
        w.min_timestamp = min(w.min_timestamp, out[0][1])
        w.max_timestamp = max(w.max_timestamp, out[-1][1])
        return True

    def write_diagnostics(self, t_ns: int, statuses) -> None:
        """One ``DiagnosticArray`` of ``statuses`` ((name, (level, message, values)),
        level 'OK' ... 'STALE') at ``t_ns``; its CDR bytes made by :mod:`.cdr`."""
        levels = {'OK': 0, 'WARN': 1, 'ERROR': 2, 'STALE': 3}
        sec, nsec = divmod(int(t_ns), 1_000_000_000)
        data = cdr.encode_diagnostic_array(sec, nsec, [
            (levels.get(level, 2), name, message, '',
             [(str(k), str(v)) for k, v in values.items()])
            for name, (level, message, values) in statuses])
        self.writer.write(self.conns['/diagnostics'], t_ns, data)

    def close(self) -> None:
        self.writer.close()


class Recorder:
    """Streams each IMU sample's estimates into the CSV and the output bag, in chunks.

    ``on_imu`` is :class:`~reckf_ros.offline.replay.Replay`'s hook; rows wait in a
    list of at most :data:`CHUNK` tuples, then go out together.
    """

    def __init__(self, csv_path: Path, bag: OutputBag, replay_getter: Callable,
                 chunk: int = CHUNK):
        self.csv = open(csv_path, 'w', encoding='utf-8', newline='\n')
        self.csv.write(','.join(CSV_COLUMNS) + '\n')
        self.bag = bag
        self.chunk = chunk
        self.rows: list = []
        self.replay = replay_getter
        self.next_diag: Optional[float] = None
        self.last_t_ns: Optional[int] = None
        self.samples = 0

    def on_imu(self, msg, mass_est, cg_est, height, height_stddev) -> None:
        if mass_est is None and cg_est is None:      # inside a filter_rate period
            return
        stamp = msg.header.stamp
        t_ns = int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)
        t = stamp.sec + stamp.nanosec * 1e-9          # as the estimators' est.t
        # plain floats only: holding the Estimate objects (dicts, arrays) until the
        # flush would age thousands of them into the GC's oldest generation
        nan = math.nan
        if cg_est is not None:
            cg = (cg_est.value, cg_est.stddev, height, height_stddev)
        else:       # no mass yet (the first sample): the CG's prior in the CSV, no message
            c = self.replay().cg_estimator
            cg = (c.estimate, c.stddev, c.height, c.height_stddev)
        self.rows.append((t, t_ns,
                          nan if mass_est is None else mass_est.value,
                          nan if mass_est is None else mass_est.stddev,
                          mass_est is not None, *cg, cg_est is not None))
        self.samples += 1
        if self.next_diag is None:
            self.next_diag = t + DIAGNOSTICS_PERIOD
        elif t >= self.next_diag:
            self.flush()
            self.diagnostics(t_ns, t)
            self.next_diag = t + DIAGNOSTICS_PERIOD
        if len(self.rows) >= self.chunk:
            self.flush()
        self.last_t_ns = t_ns

    def diagnostics(self, t_ns: int, now: Optional[float]) -> None:
        r = self.replay()
        statuses = []
        for est in (r.mass_estimator, r.cg_estimator):
            level, message, values = est.diagnostics(now)
            statuses.append((f'{est.node}: {est.state_name} estimator', (level, message, values)))
        self.bag.write_diagnostics(t_ns, statuses)

    def flush(self) -> None:
        if not self.rows:
            return
        lines, out = [], []
        wheelbase = self.replay().cg_estimator.params['wheelbase']
        for t, t_ns, mv, ms, has_m, av, asd, hv, hsd, has_c in self.rows:
            out.append((t_ns, (mv, ms) if has_m else None,
                        (av, asd, wheelbase - av, hv, hsd) if has_c else None))
            lines.append(f'{t!r},{mv!r},{ms!r},{av!r},{asd!r},{hv!r},{hsd!r}\n')
        self.csv.write(''.join(lines))
        self.bag.write_rows(out)
        self.rows.clear()

    def close(self, final_diagnostics: bool = True) -> None:
        self.flush()
        if final_diagnostics and self.last_t_ns is not None:
            self.diagnostics(self.last_t_ns, None)
        self.csv.close()
