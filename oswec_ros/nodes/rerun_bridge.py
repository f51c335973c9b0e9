"""rerun_bridge node: the twin, live in Rerun.

Subscribes to ``/flap_state``, ``/sea_state`` and ``/power`` and logs flap
pitch, PTO torque, absorbed power, elevation, the torque breakdown and a 3-D
flap on the ``sim_time`` timeline (:mod:`oswec_ros.viz`), every
``flush_period`` of wall time. With ``array`` set it follows every flap's
``/flap_N/flap_state`` and ``/flap_N/power`` and draws the N flaps at their
centres (each flap's series under ``/flap_N``). ``sink``: ``connect`` to a running viewer
(``url``, gRPC) or ``save`` to an .rrd file (``rrd_path``); ``oswec twin
--rerun spawn|web`` starts a viewer bound to 127.0.0.1 and connects this node
to it.
"""

from __future__ import annotations

from oswec_interfaces.msg import FlapState, PowerReport, SeaState

from .. import viz
from .base import Param, ParameterError, TwinNode, one_of, positive, run
from .convert import RunGate, invalid_flap_state
from ..record.schema import base_topic, expand_topics
from .params import ARRAY_PARAM, DEVICE_PARAM, RUN_ID_PARAM, load_array_param, load_device_param
from .follow import FOLLOW_PARAMS, FOLLOW_QOS, FollowsRun

NAME = "rerun_bridge"
TOPICS = {"/flap_state": FlapState, "/sea_state": SeaState, "/power": PowerReport}  # an array's: per flap


class RerunBridgeNode(FollowsRun, TwinNode):
    """Logs the twin's flap, PTO, power and sea to Rerun (a viewer or an .rrd file)."""

    PARAMS = (
        DEVICE_PARAM, ARRAY_PARAM, RUN_ID_PARAM,
        Param("sink", "connect", "connect | save", one_of("connect", "save"), "'connect' or 'save'"),
        Param("url", viz.grpc_url(9876), "viewer gRPC URL (sink connect)"),
        Param("rrd_path", "", "recording file (sink save)"),
        Param("recording_id", "twin", "Rerun recording id (the run name)"),
        Param("flush_period", 0.1, "wall time between sends [s]", positive, "> 0 [s]"),
        *FOLLOW_PARAMS,
    )

    def __init__(self):
        super().__init__(NAME)
        if self.p["sink"] == "save" and not self.p["rrd_path"]:
            raise ParameterError(f"{NAME}: parameter 'rrd_path' must be set for sink 'save'")
        array = load_array_param(self.p["array"])
        scene = (viz.FlapScene.from_array(array) if array
                 else viz.FlapScene.from_device(load_device_param(self.p["device"])))
        self.rec = viz.open_recording(self.p["recording_id"], self.p["sink"], url=self.p["url"],
                                      rrd_path=self.p["rrd_path"], scene=scene)
        viz.log_scene(self.rec, scene)
        self.logger = viz.TwinLogger(self.rec)
        self.gate = RunGate(self.p["run_id"])
        topics = expand_topics(TOPICS, array.n_flaps if array else None)
        self.follow({topic: (TOPICS[base_topic(topic)], self._on(topic), FOLLOW_QOS, False) for topic in topics})
        self.create_timer(self.p["flush_period"], self.logger.flush)
        where = self.p["rrd_path"] if self.p["sink"] == "save" else self.p["url"]
        self.get_logger().info(f"logging to Rerun ({self.p['sink']} {where})")

    def _on(self, topic: str):
        def add(msg, info) -> bool:
            if not self.gate.admit(topic, msg.run_id):
                return False
            if base_topic(topic) == "/flap_state" and invalid_flap_state(msg):
                self.gate.reject(topic)
                return False
            self.logger.add(topic, msg)
            return True
        return add

    def finish(self) -> None:
        self.stop_following()
        self.logger.flush()
        self.rec.flush(timeout_sec=10.0)
        self.rec.disconnect()  # a saved .rrd gets its footer
        self.get_logger().info(f"sent {self.logger.sent} rows to Rerun")
        if self.gate.text():
            self.get_logger().warning(self.gate.text())


NODE_CLASS = RerunBridgeNode


def main(args=None) -> int:
    return run(NAME, RerunBridgeNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
