"""The Rerun blueprint (layout) of a twin run's view.

The pitch and PTO torque series beside the 3-D view, power, elevation and the
torque breakdown below (an array's: every flap's pitch, PTO torque and power
in one view each, one torque-breakdown tab per flap).
"""

from __future__ import annotations

import rerun.blueprint as rrb

from .viz_scene import ELEVATION, PITCH, POWER, POWER_MEAN, PTO_TORQUE, TIMELINE, FlapScene, flap_entity


def blueprint(scene: FlapScene | None = None) -> rrb.Blueprint:
    """Pitch and PTO torque beside the 3-D flap; power, elevation and the torque breakdown below
    (an array's ``scene``: every flap's series in the same views, one torque tab per flap)."""
    if scene is not None and scene.positions is not None:
        return _array_blueprint(scene)
    # from the side (-y), a little up-wave and above: the pitch turns the flap in the picture plane
    side = rrb.EyeControls3D(position=(-14.0, -34.0, 4.0), look_target=(0.0, 0.0, -4.5), eye_up=(0.0, 0.0, 1.0))
    return _layout(rrb.TimeSeriesView(origin=PITCH, name="flap pitch [rad]"),
                   rrb.TimeSeriesView(origin=PTO_TORQUE, name="PTO torque [N m]"),
                   rrb.Spatial3DView(origin="/world", name="flap about its hinge", eye_controls=side),
                   rrb.TimeSeriesView(origin="/power", name="absorbed power [W]"),
                   rrb.TimeSeriesView(origin="/torque", name="torque breakdown [N m]"))


def _array_blueprint(scene: FlapScene) -> rrb.Blueprint:
    """The single flap's layout with every flap's pitch, PTO torque and power overlaid."""
    flaps = scene.flap_numbers
    lx, ly = scene.half_span
    # up-wave, off to the side and above: the row is seen along its length, each flap turning
    oblique = rrb.EyeControls3D(position=(-1.2 * lx, -1.6 * ly - lx, 0.4 * lx),
                                look_target=(0.0, 0.0, -0.4 * scene.water_depth), eye_up=(0.0, 0.0, 1.0))

    def every_flap(entity: str, name: str, *more: str) -> rrb.TimeSeriesView:
        return rrb.TimeSeriesView(origin="/", name=name,
                                  contents=[flap_entity(e, f) for f in flaps for e in (entity, *more)])

    return _layout(every_flap(PITCH, "pitch of every flap [rad]"),
                   every_flap(PTO_TORQUE, "PTO torque of every flap [N m]"),
                   rrb.Spatial3DView(origin="/world", name="the flaps about their hinges", eye_controls=oblique),
                   every_flap(POWER, "absorbed power of every flap [W]", POWER_MEAN),
                   rrb.Tabs(*(rrb.TimeSeriesView(origin=flap_entity("/torque", f),
                                                 name=f"flap {f} torque breakdown [N m]") for f in flaps)))


def _layout(pitch, pto_torque, view3d, power, torques) -> rrb.Blueprint:
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Horizontal(rrb.Vertical(pitch, pto_torque), view3d, column_shares=[1, 1]),
            rrb.Horizontal(power, rrb.TimeSeriesView(origin=ELEVATION, name="elevation at the flap [m]"), torques),
            row_shares=[3, 2]),
        rrb.TimePanel(timeline=TIMELINE, state="collapsed", play_state="following"),  # live: the newest step
        collapse_panels=True)
