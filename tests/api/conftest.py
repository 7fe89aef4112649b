"""Fixtures of the REST API tests: an app with default settings and the paper's bodies."""

from __future__ import annotations

import copy

import pytest
from api_helpers import make_client

from spinweb.api import create_app
from spinweb.schemas import BUDGET_EXAMPLE, FIG7_FREE, FIG9_SPIN_UP, FIG10_DROOP, FLYWHEEL_EXAMPLE
from spinweb.settings import Settings


@pytest.fixture(scope="session")
def app():
    return create_app(Settings(api_key=None))


@pytest.fixture(scope="session")
def client(app):
    with make_client(app) as c:
        yield c


@pytest.fixture
def droop():
    return copy.deepcopy(FIG10_DROOP)


@pytest.fixture
def free():
    return copy.deepcopy(FIG7_FREE)


@pytest.fixture
def spin_up():
    return copy.deepcopy(FIG9_SPIN_UP)


@pytest.fixture
def budget_body():
    return copy.deepcopy(BUDGET_EXAMPLE)


@pytest.fixture
def flywheel_body():
    return copy.deepcopy(FLYWHEEL_EXAMPLE)
