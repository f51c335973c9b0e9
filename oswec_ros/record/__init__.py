"""Recorded twin runs: bags in the rosbag2 MCAP layout, reading, recovery, summary, provenance.

Pure MCAP, no ROS import: a bag is read with the schemas stored in it, written with the
definitions installed by the message package. The ROS 2 side lives in ``oswec_ros.nodes``:
the ``recorder`` node writes bags, :mod:`oswec_ros.nodes.replay` republishes one.
"""

from .bag import PROVENANCE, BagExistsError, BagWriter, bag_is_being_recorded, run_id_of, run_id_span, stamp_ns
from .reader import Bag, BagError, RawMessage
from .recover import Recovery, recover
from .schema import TWIN_TOPICS, SchemaError, TopicInfo

__all__ = ["PROVENANCE", "TWIN_TOPICS", "Bag", "BagError", "BagExistsError", "BagWriter", "RawMessage",
           "Recovery", "SchemaError", "TopicInfo", "bag_is_being_recorded", "recover", "run_id_of", "run_id_span",
           "stamp_ns"]
