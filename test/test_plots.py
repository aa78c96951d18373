"""evaluate --plots writes the figures (existence and size only; nobody looks here)."""
import pathlib

from reckf_ros import evaluate
from reckf_ros.plots import write_figures

TOP = pathlib.Path(__file__).resolve().parents[1]
FIGURES = ('speed', 'acceleration', 'tyre_forces', 'mass', 'front_axle_distance')


def test_plots_for_both_fixtures(tmp_path):
    for name in ('acceleration', 'deceleration'):
        assert evaluate.main([str(TOP / 'bags' / name), '--plots', str(tmp_path)]) == 0
        for fig in FIGURES:
            path = tmp_path / f'{name}_{fig}.png'
            assert path.is_file(), path
            assert path.stat().st_size > 10_000, path


def test_plots_of_one_filter_without_recorded_inputs(tmp_path):
    results = evaluate.evaluate_bag(TOP / 'bags' / 'deceleration', algorithms=['ckf'])
    paths = write_figures(results, tmp_path / 'new_dir', name='dec')
    assert [p.name for p in paths] == [f'dec_{f}.png' for f in FIGURES]
    assert all(p.stat().st_size > 10_000 for p in paths)
