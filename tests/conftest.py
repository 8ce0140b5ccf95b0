"""Shared fixtures: designs and reduced models built once per test session."""

import dataclasses

import pytest

from mgsp_core.config import Leg, default_design
from mgsp_core.structure.modal import reduced_model


def light_legs(design, hinge_diameter_m=None, factor=1e-3):
    """The design with legs `factor` times as heavy, optionally with thinner hinges."""
    leg = design.leg
    hinge = dataclasses.replace(leg.hinge, density_kg_m3=factor * leg.hinge.density_kg_m3)
    if hinge_diameter_m is not None:
        hinge = dataclasses.replace(hinge, diameter_m=hinge_diameter_m)
    return dataclasses.replace(design, leg=Leg(
        hinge=hinge,
        bellows=dataclasses.replace(leg.bellows, mass_kg=factor * leg.bellows.mass_kg),
        connector=dataclasses.replace(leg.connector, density_kg_m3=factor * leg.connector.density_kg_m3)))


@pytest.fixture(scope="session")
def design():
    return default_design()


@pytest.fixture(scope="session")
def reduced(design):
    return reduced_model(design)
