"""The exception classes: documented, all ValueErrors, exported."""

from __future__ import annotations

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
