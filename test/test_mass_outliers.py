"""Outliers on the fixtures: 100-sigma spikes on 2 % of the IMU samples barely move
the estimates (issue 8: mass by at most 0.3 %, a by at most 1 cm), and are
counted in the diagnostics; without the innovation gate they would not be."""
import copy
import math
from pathlib import Path

import numpy as np
import pytest

from reckf_ros.offline.bag_io import bag_messages
from reckf_ros.offline.protocol import build_params
from reckf_ros.offline.replay import replay

BAGS = Path(__file__).resolve().parents[1] / 'bags'
SIGMA = 0.15          # the fixtures' true accelerometer noise (the simulator's)


def _messages(name):
    return list(bag_messages(BAGS / name))


def _spiked(messages, fraction=0.02, sigmas=100.0, sign=None, seed=5):
    """A copy with ``fraction`` of the IMU samples off by ``sigmas`` sigma
    (random sign, or all ``sign``)."""
    rng = np.random.default_rng(seed)
    out = []
    for topic, t, msg in messages:
        if topic == '/imu' and rng.random() < fraction:
            msg = copy.deepcopy(msg)
            s = sign if sign is not None else rng.choice((-1.0, 1.0))
            msg.linear_acceleration.x += s * sigmas * SIGMA
        out.append((topic, t, msg))
    return out


def _run(name, messages, **sets):
    mass_p, cg_p = build_params(BAGS / name / 'params.yaml', sets)
    return replay(messages, mass_p, cg_p, 'reckf')


@pytest.fixture(scope='module', params=['acceleration', 'deceleration'])
def fixture_runs(request):
    name = request.param
    clean = _messages(name)
    return name, clean, _run(name, clean)


@pytest.mark.parametrize('sign', [None, 1.0, -1.0])
def test_imu_spikes_move_mass_and_a_very_little(fixture_runs, sign):
    name, clean, base = fixture_runs
    res = _run(name, _spiked(clean, sign=sign))
    m0, m1 = base.mass.value[-1], res.mass.value[-1]
    a0, a1 = base.cg.value[-1], res.cg.value[-1]
    assert abs(m1 - m0) <= 0.003 * m0, (name, sign, m0, m1)
    assert abs(a1 - a0) <= 0.01, (name, sign, a0, a1)
    _, _, values = res.mass_estimator.diagnostics()
    refused = int(values.get('rejected.innovation_gate', 0))
    n_spikes = sum(1 for (t, _, m), (_, _, m2) in zip(clean, _spiked(clean, sign=sign))
                   if t == '/imu' and m is not m2)
    assert refused >= 0.8 * n_spikes, (refused, n_spikes)
    cg_values = res.cg_estimator.diagnostics()[2]
    assert int(cg_values.get('rejected.imu_spike', 0)) >= 0.8 * n_spikes


def test_without_the_gate_the_spikes_move_the_mass():
    name = 'acceleration'
    clean = _messages(name)
    spiked = _spiked(clean, sign=1.0)
    unprotected = dict(innovation_gate=float('inf'), robust_huber_k=float('inf'))
    m0 = _run(name, clean, **unprotected).mass.value[-1]
    m1 = _run(name, spiked, **unprotected).mass.value[-1]
    assert abs(m1 - m0) > 0.05 * m0
    # RECKF's Huber weight alone (no gate) holds them off
    m2 = _run(name, spiked, innovation_gate=float('inf')).mass.value[-1]
    assert abs(m2 - m0) < 0.5 * abs(m1 - m0)


def test_gate_does_not_lock_out_a_genuine_change():
    """A mass change while driving (no stop, no release) makes every innovation
    fail the gate; after gate_max_refusals in a row an update passes, and the
    estimate follows. With the re-opening (and the scale trackers, the slow one and
    Eq. S9's recent window, which sees every innovation large) off it stays."""
    import sys
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from mass_drive import drive, run
    from synthetic import segments
    force, seconds = segments((1, 0), (19, 2500))
    mass = lambda t: 1270.0 if t < 8.0 else 2000.0           # noqa: E731
    from reckf_ros.estimators import MassEstimator

    def final(**params):
        est = MassEstimator({'initial_mass': 1270.0, 'initial_mass_stddev': 20.0, **params})
        _, m, truth = run(est, drive(force, seconds, mass=mass, accel_noise=0.1))
        return m[-1], est
    m_locked, est_locked = final(gate_max_refusals=1000000, gate_scale_rate=0.0,
                                   noise_scale_jump=math.inf)
    m_open, est_open = final()
    assert est_locked.rejected['innovation_gate'] > 1000 and m_locked < 1400.0
    assert est_open.rejected['innovation_gate'] > 0
    assert abs(m_open - 2000.0) < 0.05 * 2000.0, m_open
