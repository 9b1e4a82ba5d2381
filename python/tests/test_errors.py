"""The exception classes: documented, all ValueErrors, exported."""

from __future__ import annotations

import ast
from pathlib import Path

import clutch
import clutch.errors


def test_every_exception_is_a_value_error_and_documented() -> None:
    for cls in (clutch.ParamError, clutch.ConfigError, clutch.RecordingError, clutch.InputError):
        assert issubclass(cls, clutch.ClutchError) and issubclass(cls, ValueError)
        assert cls.__doc__ and cls.__name__ in (clutch.__doc__ or "")
        assert cls.__name__ in (clutch.errors.__doc__ or "")
        assert getattr(clutch, cls.__name__) is getattr(clutch.errors, cls.__name__)


def test_public_names_have_docstrings() -> None:
    for name in clutch.__all__:
        if name in ("__version__", "STATUS_LABELS"):
            continue
        obj = getattr(clutch, name)
        assert obj.__doc__ and obj.__doc__.strip(), name


def test_the_native_module_is_private() -> None:
    assert "_clutch" not in clutch.__all__
    assert clutch.__version__ == clutch._clutch.__version__


def test_every_native_name_is_exported_or_used() -> None:
    # The native module's names come from the Rust module definition (its `__all__`; the
    # stub's `__all__` repeats them for type checkers, and mypy.stubtest holds the two
    # together); the package's are listed in its `__init__.py`. Each native name is
    # exported by the package or used by one of its modules or scripts, so the lists agree.
    package = Path(clutch.__file__).parent
    scripts = Path(__file__).resolve().parents[2] / "scripts"
    used = set()
    # The package's modules, and the project's scripts (scripts/bench_python.py times the
    # native loop itself).
    for source in [*package.glob("*.py"), *scripts.glob("*.py")]:
        for node in ast.walk(ast.parse(source.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module == "_clutch":
                used |= {alias.name for alias in node.names}
            elif isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id == "_clutch":
                used.add(node.attr)
    native = set(clutch._clutch.__all__)
    assert native, "the native module lists no names"
    assert native - used - set(clutch.__all__) == set()
    assert used - native <= {"__version__"}, used - native
    assert len(clutch.__all__) == len(set(clutch.__all__))
    assert all(hasattr(clutch, name) for name in clutch.__all__)
