"""Concurrent runs on one machine get different ROS domains."""

import subprocess
import sys

from oswec_ros.domain import reserve_domain_id


def test_a_held_domain_is_not_handed_out_again():
    mine = reserve_domain_id(start=10)
    code = f"from oswec_ros.domain import reserve_domain_id; print(reserve_domain_id(start={mine}))"
    other = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert other.returncode == 0, other.stderr
    assert int(other.stdout) != mine  # held here: the other process takes another one
    assert reserve_domain_id(start=mine) == mine  # this process already holds it
