"""Test session set-up: ROS 2 stays on this machine and logs stay out of the home folder."""

import os
import tempfile
from pathlib import Path

import pytest

from oswec_ros.rosenv import apply_defaults

# Must be set before rclpy is imported anywhere in the session.

apply_defaults(os.environ)  # LOCALHOST discovery, DDS on the loopback interface only
os.environ.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="oswec-roslog-"))
# A domain no other test session or twin run on this machine holds, so parallel runs do not mix.
if "ROS_DOMAIN_ID" not in os.environ:
    from oswec_ros.domain import hand_down
    hand_down(os.environ)  # also to the `oswec twin` subprocesses the tests start

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = REPO.parent / "shared" / "data"


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """The reference data folder ../shared/data; tests that need it skip when it is absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"reference data folder {SHARED_DATA} is absent")
    return SHARED_DATA
