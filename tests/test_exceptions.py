"""One exception root, a few field-carrying classes, and CLI flag hints added by the CLI only."""

from __future__ import annotations

import importlib
import inspect
import pkgutil
from pathlib import Path

import pytest

import hand_design
from hand_design import HandParameters, cli, exceptions
from hand_design.exceptions import ConfigError, HandDesignError, InvalidLengthError, UnknownNameError
from hand_design.sampling import Sampling

FIXTURE = Path(__file__).parent / "fixtures" / "three_finger.urdf"


def _package_errors() -> set[type]:
    found = set()
    for info in pkgutil.walk_packages(hand_design.__path__, "hand_design."):
        if info.name.endswith("__main__"):
            continue
        module = importlib.import_module(info.name)
        for _, obj in inspect.getmembers(module, inspect.isclass):
            if issubclass(obj, HandDesignError):
                found.add(obj)
    return found


def test_every_error_class_lives_in_exceptions_and_there_are_few():
    """All HandDesignError subclasses are defined in hand_design.exceptions, and there are 11 of them."""
    classes = _package_errors()
    assert {c.__module__ for c in classes} == {"hand_design.exceptions"}
    assert len(classes) == 11
    assert set(exceptions.__all__) == {c.__name__ for c in classes}


def test_errors_carry_their_fields():
    """The rule of a length error, the valid names of an unknown one, the key of a config error."""
    with pytest.raises(InvalidLengthError) as info:
        HandParameters(thumb=(0.2, 0.2, 0.2))
    assert (info.value.name, info.value.rule, info.value.values) == ("thumb", "sum", (0.2, 0.2, 0.2))
    with pytest.raises(UnknownNameError) as info2:
        Sampling.paper(engine="fast")
    assert (info2.value.kind, info2.value.name) == ("engine", "fast") and "compiled" in info2.value.valid
    assert isinstance(info2.value, ValueError) and isinstance(info2.value, KeyError)
    err = ConfigError("sampling.voxel_size", "must be > 0", value=-1)
    assert (err.key, err.value, str(err)) == (
        "sampling.voxel_size",
        -1,
        "config key 'sampling.voxel_size': must be > 0",
    )


def test_library_messages_name_parameters_and_the_cli_adds_flags(capsys):
    """The library says ranges=; the CLI line adds --range, once, on one line."""
    from hand_design.model import HandModel

    with pytest.raises(HandDesignError) as info:
        HandModel.from_urdf(FIXTURE.read_text()).make_chain("f2", "f2_tip")
    assert "ranges=" in str(info.value) and "--" not in str(info.value) and info.value.fix == ("ranges",)
    assert cli.main(["evaluate-model", str(FIXTURE), "--tip", "f2_tip"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.rstrip().endswith("(on the command line: --range JOINT LO HI)")
