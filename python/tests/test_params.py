"""Params, Gains, Config and its parts, Scenario: defaults, reprs, equality, pickling,
replace, validation."""

from __future__ import annotations

import copy
import pickle
from typing import Any

import pytest

import clutch
from clutch import (
    Config,
    GammaSchedule,
    Gains,
    InputPolicy,
    Params,
    ProjectionBox,
    Scenario,
    TravelGating,
)

ALL = [Params, Gains, TravelGating, GammaSchedule, ProjectionBox, InputPolicy, Config, Scenario]


def test_paper_defaults() -> None:
    p = Params()
    # Table I / docs/design.md §3.1 values, and the load test vector's theta = (4, 5).
    assert (p.m, p.a_a, p.p_s, p.theta, p.knots, p.y_max) == (10.0, 0.0123, 9.5e5, (4.0, 5.0), (0.0, 0.5e-3, 8e-3), 15e-3)
    g = Gains()
    assert (g.l_y, g.l_v, g.l_m, g.gamma, g.gamma_d) == (10.0, 2000.0, 1e-5, ((0.1, 0.0), (0.0, 0.1)), 4e5)
    c = Config()
    assert (c.order, c.discretisation, c.substeps, c.theta0, c.d0, c.sample_period) == (
        "full", "interval", 5, (10.0, 10.0), 50.0, 1e-3)
    # The default's least squares gate themselves; the paper's gradient laws by travel.
    assert c.gating == "always"
    assert Config.paper().gating == TravelGating(window=60, min_travel=0.05e-3)
    # The default runs without the paper's Gamma schedule (docs/accuracy.md); the paper's
    # observer has it.
    assert c.schedule is None
    assert Config.paper().schedule == GammaSchedule(lo=3e-3, hi=6e-3, factor=30.0)
    s = Scenario()
    assert (s.plant, s.duration, s.seed, s.noise_std) == ("pwm", 150.0, 1, 0.02e-3)
    assert Scenario.clean().plant == "mean_value" and Scenario.clean().noise_std is None


@pytest.mark.parametrize("cls", ALL)
def test_repr_evaluates_back_to_an_equal_object(cls: Any) -> None:
    obj = cls()
    text = repr(obj)
    assert text.startswith(cls.__name__ + "(")
    assert eval(text, vars(clutch)) == obj


@pytest.mark.parametrize("cls", ALL)
def test_pickle_and_copy_round_trip(cls: Any) -> None:
    obj = cls()
    for proto in range(2, pickle.HIGHEST_PROTOCOL + 1):
        assert pickle.loads(pickle.dumps(obj, protocol=proto)) == obj
    assert copy.copy(obj) == obj and copy.deepcopy(obj) == obj


def test_keyword_only_and_immutable() -> None:
    with pytest.raises(TypeError):
        Params(10.0)  # type: ignore[misc]
    p = Params()
    with pytest.raises(AttributeError):
        p.m = 11.0  # type: ignore[misc]
    q = p.replace(m=11.0)
    assert q.m == 11.0 and p.m == 10.0 and q != p
    with pytest.raises(TypeError):
        p.replace(no_such_field=1.0)


def test_config_options_round_trip() -> None:
    c = Config(order="reduced", discretisation="paper_impulse", substeps=20, gating="always", schedule=None,
               projection=None, theta0=(1.0, 1.0), d0=5000.0)
    assert (c.order, c.discretisation, c.substeps, c.gating, c.schedule, c.projection) == (
        "reduced", "paper_impulse", 20, "always", None, None)
    assert pickle.loads(pickle.dumps(c)) == c
    assert Config(gating="never").gating == "never"
    assert Config(gating="always") == Config()
    assert Config(gating="travel").gating == TravelGating(window=60, min_travel=0.05e-3)


@pytest.mark.parametrize(
    "build, exc, kind, field",
    [
        (lambda: Params(m=-1.0), clutch.ParamError, "not_positive", "m"),
        (lambda: Params(p_s=1e5), clutch.ParamError, "supply_below_ambient", "p_s"),
        (lambda: Params(r_0=0.8), clutch.ParamError, "valve_thresholds", "r_0"),
        (lambda: Params(knots=(0.0, 0.01, 0.005)), clutch.ParamError, "knots_out_of_order", "knots"),
        (lambda: Params(theta=(float("nan"), 1.0)), clutch.ParamError, "not_finite", "theta[0]"),
        (lambda: Gains(gamma_d=0.0), clutch.ConfigError, "gain", "gamma_d"),
        (lambda: Gains(gamma=((1.0, 2.0), (0.0, 1.0))), clutch.ConfigError, "gamma_not_positive_definite", "gamma"),
        (lambda: TravelGating(window=7), clutch.ConfigError, "out_of_range", "gating.window (must be even)"),
        (lambda: Config(substeps=0), clutch.ConfigError, "out_of_range", "discretisation.substeps"),
        (lambda: Config(d0=0.5), clutch.ConfigError, "initial_outside_box", "d0"),
        (lambda: Config(order="fast"), clutch.ConfigError, "unknown_option", "order"),
        (lambda: Config(gating="sometimes"), clutch.ConfigError, "unknown_option", "gating"),
        (lambda: Config(params=Params().replace(m=10.0), sample_period=2.0), clutch.ConfigError, "out_of_range",
         "sample_period"),
        (lambda: Scenario(plant="steam"), clutch.ParamError, "unknown_option", "plant"),
        (lambda: Scenario(duration=-1.0), clutch.ParamError, "out_of_range", "duration"),
        (lambda: Scenario(noise_std=-1.0), clutch.ParamError, None, None),
    ],
)
def test_invalid_values_raise_the_documented_exception(build: Any, exc: type, kind: Any, field: Any) -> None:
    with pytest.raises(exc) as info:
        build()
    err = info.value
    assert isinstance(err, ValueError) and isinstance(err, clutch.ClutchError)
    if kind is not None:
        assert (err.kind, err.field) == (kind, field)
    assert str(err)  # the Rust message, naming the value


def test_the_paper_configuration_is_table_iv() -> None:
    # Config.paper() is the paper's observer: Table IV gains, the first initial condition.
    p = clutch.Config.paper()
    g = p.gains
    assert (g.l_y, g.l_v, g.l_m, g.gamma, g.gamma_d) == (10.0, 2000.0, 1e-5, ((0.1, 0.0), (0.0, 0.1)), 4e5)
    assert (p.order, p.theta0, p.d0, p.substeps) == ("full", (10.0, 10.0), 50.0, 10)
    assert p.schedule == clutch.GammaSchedule(lo=3e-3, hi=6e-3, factor=30.0)
