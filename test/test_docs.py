"""The README's parameter table is the one parameters.py prints."""
import pathlib
import subprocess
import sys

TOP = pathlib.Path(__file__).resolve().parents[1]


def test_readme_parameter_table_matches_code():
    table = subprocess.run([sys.executable, str(TOP / 'scripts' / 'param_table.py')],
                           capture_output=True, text=True, check=True).stdout.strip()
    readme = (TOP / 'README.md').read_text()
    start = readme.index('<!-- param-table -->') + len('<!-- param-table -->')
    end = readme.index('<!-- /param-table -->')
    assert readme[start:end].strip() == table, 'regenerate with scripts/param_table.py'
