"""Configurations as JSON: the same text in Python and the `clutch` program."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import clutch


def test_configs_travel_as_json_between_python_and_the_program() -> None:
    for config in (clutch.Config(), clutch.Config.paper(), clutch.Config(theta0=(1.0, 1.0), d0=5000.0, order="reduced")):
        text = config.to_json()
        assert clutch.Config.from_json(text) == config
        assert clutch.Config.from_dict(config.to_dict()) == config
        assert json.loads(text) == config.to_dict()
    assert clutch.Config.from_json(clutch.Config().to_json()) != clutch.Config.paper()
    # Strict: an unknown or repeated key at any level is refused, naming it.
    d = clutch.Config().to_dict()
    d["gains"]["l_yy"] = 1.0
    with pytest.raises(clutch.ConfigError, match="l_yy"):
        clutch.Config.from_dict(d)
    with pytest.raises(clutch.ConfigError, match="`d0` is given twice"):
        clutch.Config.from_json('{"d0": 1, "d0": 2}')
    # The program's observer files load as they are, with their bases.
    root = Path(__file__).resolve().parents[2]
    observers = clutch.load_observers(root / "docs" / "studies" / "table-v.json")
    names = [n for n, _ in observers]
    assert "paper_full_ic1" in names and "default_full_ic1" in names
    by_name = dict(observers)
    assert by_name["paper_full_ic1"] == clutch.Config.paper()
    assert by_name["default_full_ic1"] == clutch.Config()
    assert isinstance(by_name["ukf_ic1"], clutch.Ukf)
    text = '{"observers": [{"name": "mine", "base": "paper", "config": {"d0": 3000}}]}'
    [(name, config)] = clutch.load_observers(text)
    assert name == "mine" and config.d0 == 3000.0 and config.gains == clutch.Config.paper().gains
    with pytest.raises(clutch.ConfigError, match="part of the truth"):
        clutch.load_observers('{"observers": [{"name": "o", "truth": ["load"]}]}')
    with pytest.raises(clutch.ConfigError, match="Config.from_json"):
        clutch.load_observers('{"d0": 3000}')
