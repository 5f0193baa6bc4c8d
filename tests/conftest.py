"""Shared fixtures: one real local Ray session per test module that needs one."""

import pytest
import ray


@pytest.fixture(scope="module")
def ray_session():
    """A real 2-CPU Ray session, as on the CI machine."""
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()
