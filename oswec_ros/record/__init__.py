"""Recorded twin runs: bags in the rosbag2 MCAP layout, reading, recovery, summary, provenance.

Everything here but :mod:`oswec_ros.record.replay` (which republishes a bag over
ROS 2) works without ROS: a bag is read with the schemas stored in it.
"""

from .bag import PROVENANCE, BagExistsError, BagWriter, stamp_ns
from .reader import Bag, BagError, RawMessage
from .recover import Recovery, recover
from .schema import TWIN_TOPICS, SchemaError, TopicInfo

__all__ = ["PROVENANCE", "TWIN_TOPICS", "Bag", "BagError", "BagExistsError", "BagWriter", "RawMessage",
           "Recovery", "SchemaError", "TopicInfo", "recover", "stamp_ns"]
