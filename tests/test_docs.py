"""The netlist reference page is generated from the schema, and every example in it parses and solves."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import lineanalog
from conftest import check_invariants
from lineanalog.model import schema

DOCS = Path(__file__).resolve().parent.parent / "docs"


def test_reference_page_is_up_to_date():
    page = (DOCS / "netlist.md").read_text(encoding="utf-8")
    assert page == schema.reference_markdown() + "\n", "regenerate: python -m lineanalog.model.schema > docs/netlist.md"


@pytest.mark.parametrize("title, text", schema.EXAMPLES + (("template", schema.TEMPLATE),),
                         ids=[t for t, _ in schema.EXAMPLES] + ["template"])
def test_examples_parse_and_solve(title, text):
    network = lineanalog.parse_netlist(text, source=title)
    solution = lineanalog.solve(network)
    check_invariants(solution)  # the default's rounding bound (residuals measured ≤ 2.8ε; 1e-11 had been set)


def test_every_schema_field_is_documented_with_a_unit():
    from lineanalog.model import units

    for section, fields in schema.SECTIONS.items():
        for field in fields:
            assert field.description, (section, field.name)
            for dimension in filter(None, field.dimension.split("|")):
                assert dimension in units.DIMENSIONS, (section, field.name, dimension)


def test_paper_fig6_polynomials_go_in_verbatim():
    """The dog aorta's A0/Ar and E/Er, written with coordinate x and scale 36 cm, give the paper's values."""
    network = lineanalog.examples.load("dog-aorta-fig6")
    vessel = network.vessels[0]
    x = np.array([-36.0, -18.0, -9.0, 0.0])  # cm
    u = x / 36
    s = (x + 36) * 1e-2
    area_ratio = 1 - 2.52 * u + 0.648 * u**2 - 1.87 * u**3
    stiffness_ratio = 1 + 2.5356 * u + 2.3063 * u**2 + 0.7347 * u**3
    # 1e-14: the same polynomial evaluated two ways; rounding only
    np.testing.assert_allclose(vessel.area(s) / vessel.area(0.36), area_ratio, rtol=1e-14)
    np.testing.assert_allclose(vessel.stiffness(s) / vessel.stiffness(0.36), stiffness_ratio, rtol=1e-13)
    assert float(vessel.wave_speed(0.36)) == pytest.approx(5.0, rel=1e-12)  # c_r = 500 cm/s
