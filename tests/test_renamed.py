"""The names renamed in 0.2 (lineanalog._moved.RENAMED): each old name still gives its object with a
DeprecationWarning naming the replacement, and the renamed functions keep their rules."""

from __future__ import annotations

import dataclasses
import importlib

import pytest

import lineanalog
from lineanalog._moved import RENAMED
from lineanalog.circuit.analogue import with_cells
from lineanalog.study.cohort import subjects_per_chunk
from lineanalog.study.runner import variants_per_chunk

ENTRIES = [(module, old, entry) for module, names in RENAMED.items() for old, entry in names.items()]


@pytest.mark.parametrize("module, old, entry", ENTRIES, ids=[f"{m}.{o}" for m, o, _ in ENTRIES])
def test_an_old_name_warns_naming_its_replacement_and_gives_the_object(module, old, entry):
    target = importlib.import_module(module)
    replacement = entry.replacement or f"{module}.{entry.serves}"
    with pytest.warns(DeprecationWarning, match=replacement.split("(")[0].replace(".", r"\.")):
        value = getattr(target, old)
    assert value is getattr(target, entry.serves)
    with pytest.warns(DeprecationWarning, match="goes in lineanalog 0.3"):
        exec(f"from {module} import {old}", {})  # the import form goes through the module's __getattr__ too
    assert old not in target.__all__  # `import *` does not warn
    assert entry.replacement or (entry.serves in target.__all__)  # a plain rename: the new name is public
    with pytest.raises(AttributeError, match="no attribute 'no_such_name'"):
        target.no_such_name  # noqa: B018  (other names still fail as before)


@pytest.mark.parametrize("n, expected", [(0, 1), (1, 1), (64, 1), (65, 2), (640, 10), (64 * 256, 256),
                                         (64 * 256 + 1, 256), (10**7, 256)])
def test_a_study_is_cut_into_about_64_chunks_of_at_most_256_variants(n, expected):
    assert variants_per_chunk(n) == expected


@pytest.mark.parametrize("n, expected", [(0, 1), (1, 1), (16, 1), (17, 2), (4374, 274), (16 * 512, 512),
                                         (16 * 512 + 1, 512), (10**7, 512)])
def test_a_cohort_is_cut_into_about_16_chunks_of_at_most_512_subjects(n, expected):
    assert subjects_per_chunk(n) == expected  # 4374: the whole cohort, 274 a chunk (docs/cohort/scaling.md)


def test_the_validations_with_cells_is_the_circuit_layers_with_its_old_argument_order():
    """Cells and shape as lineanalog.circuit.analogue.with_cells gives them, for every vessel: also one with its
    own discretisation, which the old form (a new network default) had left with its own cells."""
    from lineanalog.analysis import validation

    network = lineanalog.examples.load("bifurcation")
    first = network.vessels[0]
    network = dataclasses.replace(network, vessels=[dataclasses.replace(first, discretisation={"cells": 3}),
                                                    *network.vessels[1:]], check_on_init=False)
    with pytest.warns(DeprecationWarning, match=r"lineanalog\.circuit\.analogue\.with_cells"):
        old = validation.with_cells(network, "exact", 5)
    new = with_cells(network, 5, "exact")
    for vessel, expected in zip(old.vessels, new.vessels):
        assert vessel.discretisation == expected.discretisation
        rule = old.discretisation.for_vessel(vessel)
        assert (rule.rule, rule.cells, rule.shape) == ("cells", 5, "exact")
