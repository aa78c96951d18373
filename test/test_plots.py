"""The figures show the run: each plotted line's data against the trace it comes from."""
import pathlib
import struct

import numpy as np
import pytest
from matplotlib.colors import to_hex

from reckf_ros.offline import evaluate
from reckf_ros.offline.plots import COLORS, DPI, FIGURES, make_figures, write_figures
from reckf_ros.offline.replay import TRUTH_A, TRUTH_MASS

pytestmark = pytest.mark.slow        # matplotlib figures

TOP = pathlib.Path(__file__).resolve().parents[1]


@pytest.fixture(scope='module')
def run():
    bag = TOP / 'bags' / 'deceleration'
    results = evaluate.evaluate_bag(bag, algorithms=['ckf', 'reckf'], record_inputs=True)
    return results, make_figures(results, name='deceleration')


def lines(ax, color):
    """The axes' lines drawn in ``color``."""
    return [ln for ln in ax.get_lines() if to_hex(ln.get_color()) == to_hex(color)]


def xy(line):
    return np.asarray(line.get_xdata(), dtype=float), np.asarray(line.get_ydata(), dtype=float)


def assert_same(got, want):
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9, equal_nan=True)


@pytest.mark.parametrize('which, figure, truth_topic, innov_scale',
                         [('mass', 'mass', TRUTH_MASS, 1.0),
                          ('cg', 'front_axle_distance', TRUTH_A, 1e-3)])
def test_estimate_figures_plot_each_filter_its_truth_and_innovations(run, which, figure,
                                                                     truth_topic, innov_scale):
    results, figs = run
    axes = figs[figure].axes
    ref = results['reckf']
    t0 = ref.t0
    for alg in ('ckf', 'reckf'):
        trace = getattr(results[alg], which)
        (line,) = lines(axes[0], COLORS[alg])
        x, y = xy(line)
        assert_same(x, trace.t - t0)
        assert_same(y, trace.value)
        for k in range(trace.innovation.shape[1]):           # one axes per innovation
            (dots,) = lines(axes[1 + k], COLORS[alg])
            x, y = xy(dots)
            assert_same(x, trace.t - t0)
            assert_same(y, trace.innovation[:, k] * innov_scale)
    (truth,) = lines(axes[0], COLORS['truth'])
    tt, vv = ref.truth[truth_topic]
    x, y = xy(truth)
    assert_same(x, np.append(tt - t0, ref.t_end - t0))      # held to the end of the bag
    assert_same(y, np.append(vv, vv[-1]))
    assert truth.get_drawstyle() == 'steps-post'
    assert axes[-1].get_xlim() == pytest.approx((0.0, ref.t_end - t0))
    # the +-2 sigma band of RECKF spans the trace's 2 stddev at every sample
    bands = [c for c in axes[0].collections
             if to_hex(c.get_facecolor()[0][:3]) == COLORS['reckf']]
    assert len(bands) == 1
    verts = bands[0].get_paths()[0].vertices      # start, lower curve, upper reversed
    tr = getattr(ref, which)
    n = len(tr)
    lower, upper = verts[1:n + 1], verts[n + 2:2 * n + 2][::-1]
    assert_same(lower[:, 0], tr.t - t0)
    assert_same(lower[:, 1], tr.value - 2 * tr.stddev)
    assert_same(upper[:, 1], tr.value + 2 * tr.stddev)


def test_input_figures_plot_the_recorded_signals(run):
    results, figs = run
    ref = results['reckf']
    t0 = ref.t0
    R, J = (ref.mass_estimator.params[k] for k in ('wheel_radius', 'wheel_inertia'))
    # speed: the velocity topic in km/h, and each axle's mean wheel speed x R
    ax = figs['speed'].axes[0]
    vel, ws = ref.inputs['velocity'], ref.inputs['wheel_speed']
    (ground,) = lines(ax, 'black')
    assert_same(xy(ground)[0], vel[:, 0] - t0)
    assert_same(xy(ground)[1], vel[:, 1] * 3.6)
    (front,) = lines(ax, '#2ca02c')
    assert_same(xy(front)[1], ws[:, 1:3].mean(axis=1) * R * 3.6)
    # acceleration: the raw a_x of the trace, and a smoothed line within its range
    ax = figs['acceleration'].axes[0]
    raw = [ln for ln in ax.get_lines() if to_hex(ln.get_color()) == to_hex('0.6')]
    assert_same(xy(raw[0])[1], ref.mass.a_x)
    (smooth,) = lines(ax, 'black')
    y = xy(smooth)[1]
    assert y.size == ref.mass.a_x.size
    assert ref.mass.a_x.min() <= y.min() and y.max() <= ref.mass.a_x.max()
    # tyre forces: front + rear = total, and the total is (sum T - J sum dw/dt) / R
    ax = figs['tyre_forces'].axes[0]
    (f_front,) = lines(ax, '#2ca02c')
    (f_rear,) = lines(ax, '#9467bd')
    (total,) = lines(ax, 'black')
    assert_same(xy(f_front)[1] + xy(f_rear)[1], xy(total)[1])
    tq = ref.inputs['wheel_torque']
    assert_same(xy(total)[0], tq[:, 0] - t0)
    # decelerating: braking forces, negative over the braking phase
    assert np.median(xy(total)[1]) < 0


def test_pngs_are_written_at_the_figure_size(run, tmp_path):
    results, _ = run
    paths = write_figures(results, tmp_path / 'new_dir', name='dec')
    assert [p.name for p in paths] == [f'dec_{f}.png' for f in FIGURES]
    for p in paths:
        head = p.read_bytes()[:24]
        assert head[:8] == b'\x89PNG\r\n\x1a\n', p
        width, height = struct.unpack('>II', head[16:24])
        assert width == round(10.0 * DPI), p


def test_one_filter_without_recorded_inputs():
    results = evaluate.evaluate_bag(TOP / 'bags' / 'deceleration', algorithms=['ckf'])
    figs = make_figures(results, name='dec')
    (line,) = lines(figs['mass'].axes[0], COLORS['ckf'])
    assert_same(xy(line)[1], results['ckf'].mass.value)
    assert not lines(figs['mass'].axes[0], COLORS['reckf'])
    # no inputs recorded: the tyre-force figure shows the force the mass filter used
    (total,) = lines(figs['tyre_forces'].axes[0], 'black')
    assert_same(xy(total)[1], results['ckf'].mass.extra['force'])
