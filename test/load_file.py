"""A script or launch file of the repository imported as a module (it is no package)."""
import importlib.util


def module_from_file(name, path):
    """The module ``name`` executed from the file ``path``."""
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
