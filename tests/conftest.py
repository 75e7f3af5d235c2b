import functools

import pytest
import typer.testing

import cooplift as cl


@pytest.fixture(scope="session")
def thesis_322():
    """The 3.2.2 run, simulated once per test session."""
    return cl.simulate(cl.load_scenario("thesis/3.2.2"))


@pytest.fixture(scope="session", autouse=True)
def _cli_command_built_once():
    """typer's CliRunner builds the click command from every command's signature on each
    invoke (about 50 ms for cooplift's, more than refusing a document takes; the fuzz tests
    invoke it some 500 times): build each app's command once per session."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(typer.testing, "_get_command", functools.cache(typer.testing._get_command))
        yield
