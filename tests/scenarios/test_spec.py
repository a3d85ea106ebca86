"""ScenarioSpec, ScenarioOption and Goal: options checked against the scenario's declaration, immutable
specs, goals that fail on NaN."""

from __future__ import annotations

import math

import pytest

from sysid.errors import InputError
from sysid.scenarios import Goal, ScenarioOption, ScenarioSpec


def test_options_take_the_scenario_defaults_and_read_as_attributes():
    spec = ScenarioSpec(name="hug", model="nominal", target_width=0.3)
    assert spec.target_width == 0.3 and spec.options == {"target_width": 0.3}
    assert ScenarioSpec(name="alpha", model="nominal").alpha is True
    assert ScenarioSpec(name="handshake", model="nominal", options={"reference": "fixed"}).reference == "fixed"
    with pytest.raises(AttributeError):
        spec.alpha  # noqa: B018 - not an option of the hug
    with pytest.raises(AttributeError, match="immutable"):
        spec.seed = 3


def test_as_dict_keeps_the_metadata_order_with_only_the_scenario_options():
    spec = ScenarioSpec(name="alpha", model="nominal", alpha=False)
    assert list(spec.as_dict()) == ["name", "robot", "model", "params", "alpha", "observer_gain", "duration", "seed",
                                    "truth_seed"]
    assert spec == ScenarioSpec(name="alpha", model="nominal", options={"alpha": False})
    assert spec != ScenarioSpec(name="alpha", model="nominal")
    assert hash(spec) == hash(ScenarioSpec(name="alpha", model="nominal", options={"alpha": False}))


@pytest.mark.parametrize("kwargs, fragment", [
    ({"name": "hug", "target_width": 1.5}, "--target-width must be 0.1..1.0 m, got 1.5"),
    ({"name": "hug", "target_width": math.nan}, "--target-width must be 0.1..1.0 m"),
    ({"name": "handshake", "reference": "loose"}, "--reference must be variable or fixed, got 'loose'"),
    ({"name": "alpha", "alpha": "yes"}, "--alpha must be true or false"),
    ({"name": "alpha", "target_width": 0.3}, "--target-width: not an option of scenario alpha (it takes --alpha)"),
    ({"name": "handshake", "duration": 5.0}, "--duration must be 11..3600 s for handshake"),
    ({"name": "alpha", "duration": 0.001}, "--duration must be 0.02..3600 s for alpha"),
    ({"name": "alpha", "observer_gain": 0.0}, "--gain must be a finite observer gain"),
    ({"name": "dance"}, "unknown scenario 'dance'"),
])
def test_bad_specs_are_refused_naming_the_flag(kwargs, fragment):
    with pytest.raises(InputError) as info:
        ScenarioSpec(model="nominal", **kwargs)
    assert fragment in str(info.value)


def test_specs_copy_and_pickle_through_their_checks():
    import copy
    import pickle

    spec = ScenarioSpec(name="hug", model="nominal", target_width=0.3, seed=4)
    assert copy.deepcopy(spec) == spec == pickle.loads(pickle.dumps(spec))


def test_params_model_needs_a_file():
    with pytest.raises(InputError, match="--params params.json"):
        ScenarioSpec(name="alpha")


def test_goal_sense_and_nan():
    assert Goal("x", 1.0, 2.0, "<=").met and not Goal("x", 3.0, 2.0, "<=").met
    assert Goal("x", 3.0, 2.0, ">=").met and not Goal("x", math.nan, 2.0, ">=").met
    assert Goal("x", math.nan, 2.0, "<=").text().startswith("MISSED")
    with pytest.raises(InputError):
        Goal("x", 1.0, 2.0, "<")


def test_option_declarations_are_checked():
    with pytest.raises(InputError, match="lower-case identifier"):
        ScenarioOption("Target-Width", "float", 0.5, "x")
    with pytest.raises(InputError, match="not among"):
        ScenarioOption("mode", "choice", "c", "x", choices=("a", "b"))
    assert ScenarioOption("push_nm", "float", 1.0, "x").flag == "--push-nm"
    import dataclasses

    from sysid.scenarios import get_scenario

    with pytest.raises(InputError, match="shadow ScenarioSpec fields"):
        dataclasses.replace(get_scenario("alpha"), options=(ScenarioOption("seed", "float", 1.0, "x"),))
