"""No module of the package is over 600 lines (issue 18): a module that grows past
it is split along a seam (one concept a file), not squeezed."""
from __future__ import annotations

import pathlib

TOP = pathlib.Path(__file__).resolve().parents[1]
MAX_LINES = 600


def _line_counts() -> dict:
    return {str(p.relative_to(TOP)): len(p.read_text(encoding='utf-8').splitlines())
            for p in sorted((TOP / 'reckf_ros').rglob('*.py'))}


def test_no_module_over_600_lines():
    counts = _line_counts()
    assert len(counts) > 20                  # the package was found
    over = {name: n for name, n in counts.items() if n > MAX_LINES}
    assert not over, f'modules over {MAX_LINES} lines (split them): {over}'
