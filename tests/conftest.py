"""Shared fixtures: the default airframe and quiet, exact variants of it."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import settings

from lab.model.airframe import Airframe
from lab.schema.airframe import load_airframe

# property tests draw the same examples on every run, so CI cannot flake on a new draw
settings.register_profile("lab", derandomize=True, deadline=None, print_blob=True)
settings.load_profile("lab")


@pytest.fixture(scope="session")
def ardrone() -> Airframe:
    return load_airframe("ardrone2")


@pytest.fixture(scope="session")
def ardrone_no_drag(ardrone: Airframe) -> Airframe:
    return dataclasses.replace(ardrone, drag_B=np.zeros(3))
