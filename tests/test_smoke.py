"""Smoke tests: the package imports, says its version, registers its environments and exposes
one exception tree."""

from __future__ import annotations

import importlib.metadata

import gymnasium as gym
import pytest
import tsd
from tsd import _tsd


def test_package_imports_and_reports_the_installed_version() -> None:
    assert tsd.__version__ == _tsd.__version__, "the package and the native module disagree"
    assert tsd.__version__ == importlib.metadata.version("tsd"), (
        "tsd.__version__ is not the version of the installed distribution"
    )


def test_bundled_maps_are_listed_in_order() -> None:
    assert tsd.maps() == ["corridor", "simple_polygon", "complex_polygon", "maze"]


def test_environment_ids_are_registered() -> None:
    for env_id in ("tsd/PushBox-v0", "tsd/Transport-v0"):
        assert env_id in gym.envs.registration.registry, f"{env_id} is not registered"


def test_reimporting_does_not_register_twice() -> None:
    import importlib

    importlib.reload(tsd)  # would warn ("overriding environment") if it registered again
    assert "tsd/PushBox-v0" in gym.envs.registration.registry


@pytest.mark.parametrize(
    ("cls", "base"),
    [
        (tsd.MapError, tsd.TsdError),
        (tsd.PlanError, tsd.TsdError),
        (tsd.ModelError, tsd.TsdError),
        (tsd.ConfigError, tsd.TsdError),
        (tsd.SimError, tsd.TsdError),
        (tsd.ActionError, tsd.SimError),
        (tsd.ResetNeeded, tsd.SimError),
        (tsd.TsdError, Exception),
    ],
)
def test_exception_tree_has_one_root(cls: type, base: type) -> None:
    assert issubclass(cls, base), f"{cls.__name__} does not derive from {base.__name__}"


def test_no_exception_is_a_catch_all_value_error() -> None:
    for cls in (tsd.TsdError, tsd.MapError, tsd.PlanError, tsd.ModelError, tsd.ConfigError):
        assert not issubclass(cls, ValueError), f"{cls.__name__} is a ValueError"


def test_exceptions_live_in_the_native_module() -> None:
    assert tsd.MapError.__module__ == "tsd._tsd"
    assert tsd.Map.__module__ == "tsd._tsd"


def test_everything_in_all_exists() -> None:
    missing = [name for name in tsd.__all__ if not hasattr(tsd, name)]
    assert not missing, f"tsd.__all__ names missing attributes: {missing}"
