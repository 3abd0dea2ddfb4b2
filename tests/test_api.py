"""The public API is declared: __all__ matches the package, and no export shadows a module."""

import importlib
import pkgutil

import physzeros


def test_all_names_exist_and_are_unique():
    assert len(set(physzeros.__all__)) == len(physzeros.__all__)
    for name in physzeros.__all__:
        assert hasattr(physzeros, name), name


def test_no_export_shadows_a_submodule():
    # `import physzeros.validate as v` must give the module, not a function of the same name
    for info in pkgutil.iter_modules(physzeros.__path__):
        if info.name.startswith("_"):
            continue  # __main__ runs the CLI on import
        mod = importlib.import_module(f"physzeros.{info.name}")
        assert getattr(physzeros, info.name) is mod, info.name


def test_catalogue_names_every_export():
    for name in physzeros.__all__:
        assert name in physzeros.__doc__, name
