"""ROS isolation: every test gets its own domain id and only talks over localhost."""

import itertools
import os
import random

import pytest

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_DOMAIN_ID", None)

# Domain ids 100-199, a random start per session so two suites on one machine rarely meet.
_ids = itertools.count(random.Random(os.getpid()).randrange(100))


@pytest.fixture
def domain_id() -> int:
    return 100 + next(_ids) % 100
