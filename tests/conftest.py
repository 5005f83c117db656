"""Fixtures shared by several test files."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def ray_session():
    """One local Ray for the whole session, started on first use and shut down at the end.

    Ray cannot be started twice in one process without ``ignore_reinit_error``,
    which would make each file's result depend on which file ran first.
    """
    import ray

    assert not ray.is_initialized(), "something started Ray outside this fixture"
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


@pytest.fixture
def scenario_without_teacher():
    """The name of a registered scenario with no scripted teacher (docs/extending.md's example drill; every
    scenario of the paper has one), unregistered afterwards."""
    from envs import scenarios
    from tests import example_scenario

    example_scenario.register()
    try:
        yield example_scenario.NAME
    finally:
        scenarios.unregister_scenario(example_scenario.NAME)
