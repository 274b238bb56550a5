from __future__ import annotations

import pytest

from glowsim.errors import UserError
from glowsim.strategies.base import Strategy, StrategyResult
from glowsim.strategies.registry import OPTIMIZERS, Registry, make_optimizer
from glowsim.rng import generator


def test_duplicate_name_refused_with_clear_error():
    reg = Registry("widget")
    reg.add("alpha", object(), "first")
    with pytest.raises(UserError, match="cannot register widget 'alpha' twice"):
        reg.add("alpha", object(), "second")


def test_unknown_name_lists_known_and_suggests():
    reg = Registry("strategy")
    reg.add("nf_grad", 1, "x")
    reg.add("default", 2, "y")
    with pytest.raises(UserError) as err:
        reg.get("nf_gard")
    text = err.value.one_line()
    assert "unknown strategy 'nf_gard'" in text and "default, nf_grad" in text
    assert "did you mean 'nf_grad'" in text and "\n" not in text


def test_bad_names_refused():
    reg = Registry("widget")
    for bad in ("", "Upper", "9lives", "has-dash", "a b"):
        with pytest.raises(UserError, match="lower case"):
            reg.add(bad, 1)


def test_decorator_reads_name_and_description_from_class():
    reg = Registry("strategy")

    @reg.register()
    class Fixed(Strategy):
        name = "fixed_test"
        description = "the camera's defaults,\n  auto modes off"

        def run(self, context):
            return StrategyResult(x=context.defaults, evaluations=0)

    entry = reg.entry("fixed_test")
    assert entry.obj is Fixed and entry.description == "the camera's defaults, auto modes off"
    assert reg.names() == ["fixed_test"] and "fixed_test" in reg and len(reg) == 1


def test_select_spec():
    reg = Registry("strategy")
    for name in ("default", "auto", "nf", "nf_grad"):
        reg.add(name, name)
    assert reg.select("nf_grad") == ["nf_grad"]
    assert reg.select("nf, default,nf") == ["nf", "default"]
    assert reg.select("all") == ["default", "auto", "nf", "nf_grad"]
    assert reg.select("all", all_names=["nf"]) == ["nf"]
    with pytest.raises(UserError, match="unknown strategy 'bogus'"):
        reg.select("nf,bogus")
    with pytest.raises(UserError, match="empty"):
        reg.select("nf,,auto")


def test_builtin_optimizers_load_lazily():
    assert {"ga", "cma"} <= set(OPTIMIZERS.names())
    with pytest.raises(UserError, match="unknown optimizer 'gaa'.*known: .*ga"):
        OPTIMIZERS.get("gaa")


def test_make_optimizer_unknown_setting_is_user_error():
    with pytest.raises(UserError, match="optimizer 'ga'.*budget"):
        make_optimizer("ga", 3, generator(0), budget=10)
