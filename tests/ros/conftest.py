"""ROS isolation: every test gets its own domain id and only talks over localhost."""

import os

import pytest

# swarm_system: the package's own fixture (users enable it with pytest_plugins; a conftest below
# the rootdir may not, so it is imported here).
from swarm_nf_ros.ros.testing import next_domain_id, swarm_system  # noqa: F401

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_DOMAIN_ID", None)


@pytest.fixture
def domain_id() -> int:
    return next_domain_id()
