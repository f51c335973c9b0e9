"""oswec_ros: a digital twin of an oscillating surge wave energy converter (OSWEC).

Pipeline (one module per physical step):
site -> design -> hydro -> waves -> dynamics -> pto / power -> chain (headless)
-> nodes (ROS 2) -> record / replay / view.

Units are SI throughout. Sign convention for power, used everywhere: absorbed
power P = -M_pto * theta' is positive when the PTO takes energy from the flap.
"""

__version__ = "0.1.0"
