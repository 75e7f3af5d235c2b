import pytest

import cooplift as cl


@pytest.fixture(scope="session")
def thesis_322():
    """The 3.2.2 run, simulated once per test session."""
    return cl.simulate(cl.load_scenario("thesis/3.2.2"))
