"""The Foxglove layout shipped as ``config/foxglove_layout.json``, built with foxglove-sdk.

One layout for the live view (``hovercraft graph --live``) and for recorded bags (their
topics, types and schemas are the same): a 3D panel in the ``world`` frame (walls, the
craft's ``base_link`` and the 8 ``facet_*`` frames from ``/tf`` and ``/tf_static``, the
ground-truth pose), the 8 optic-flow readings plotted in rad/s (the Range ``range`` field:
a flow, not a distance, so never drawn as a Range cone), the heading and its set-point,
the commands, and the diagnostics.  Topic names are those of ``hovercraft graph``'s
namespace ``/hovercraft``.

``python -m hovercraft_sim.data.foxglove_layout [FILE]`` writes it (default: the shipped file);
test/test_live.py checks that the shipped file is what this module builds.
"""

from __future__ import annotations

import sys
from pathlib import Path

from hovercraft_autopilot.conventions import (
    CMD_WRENCH,
    COMPASS,
    DIAGNOSTICS,
    HEADING_SETPOINT,
    NAMESPACE,
    ODOM,
    WALLS,
    facet_topic,
    full_name,
)
from hovercraft_autopilot.facets import FACET_NAMES

INSTALL_HINT = "the live view needs foxglove-sdk: pip install 'saccadic_hovercraft[live]'"


def foxglove_available() -> bool:
    """Whether the foxglove-sdk package can be imported (the live view's optional extra)."""
    import importlib.util

    return importlib.util.find_spec("foxglove") is not None


SHIPPED = Path(__file__).resolve().parents[2] / "config" / "foxglove_layout.json"


def _t(topic: str) -> str:
    return full_name(topic, NAMESPACE)


def series_paths() -> list[str]:
    """Every message path the layout plots (``/topic.field``)."""
    return ([f"{_t(facet_topic(n))}.range" for n in FACET_NAMES]
            + [f"{_t(COMPASS)}.vector.z", f"{_t(HEADING_SETPOINT)}.vector.z"]
            + [f"{_t(CMD_WRENCH)}.wrench.{f}" for f in ("force.x", "force.y", "torque.z")])


def build_layout() -> str:
    """The layout as JSON text (needs foxglove-sdk)."""
    import foxglove.layouts as fl

    def plot(title: str, paths: list[tuple[str, str]], unit: str) -> fl.PlotPanel:
        return fl.PlotPanel(title=title, config=fl.PlotConfig(
            paths=[fl.PlotSeries(value=v, label=label) for v, label in paths],
            y_axis_label=unit, show_legend=True, following_view_width=10.0))

    paths = series_paths()
    scene = fl.ThreeDeePanel(title="world: walls, hull, facets", config=fl.ThreeDeeConfig(
        fixed_frame="world", follow_tf="world", follow_mode="follow-none",
        topics={
            _t(WALLS): fl.BaseRendererRosMarkerTopicSettings(visible=True),
            _t(ODOM): fl.BaseRendererPoseTopicSettings(visible=True),
        },
        scene=fl.BaseRendererSceneSettings(transforms=fl.BaseRendererTransforms(
            show_label=True, axis_size=0.1))))
    flow = plot("optic flow [rad/s] (Range.range: a flow, not a distance)",
                [(p, n) for p, n in zip(paths[:8], FACET_NAMES, strict=True)], "rad/s")
    heading = plot("heading and set-point [rad]",
                   [(paths[8], "compass"), (paths[9], "set-point")], "rad")
    commands = plot("cmd_wrench [N, N m]", [(paths[10], "fx"), (paths[11], "fy"),
                                            (paths[12], "tz")], "N, N m")
    diagnostics = fl.DiagnosticsSummaryPanel(title="diagnostics",
                                             config=fl.DiagnosticsSummaryConfig(
                                                 topic_to_render=DIAGNOSTICS))
    layout = fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=3, content=scene),
        fl.SplitItem(proportion=2, content=fl.SplitContainer(direction="column", items=[
            fl.SplitItem(proportion=2, content=flow),
            fl.SplitItem(proportion=1, content=heading),
            fl.SplitItem(proportion=1, content=commands),
            fl.SplitItem(proportion=1, content=diagnostics),
        ])),
    ]))
    return layout.to_json() + "\n"


def main(argv: list[str] | None = None) -> int:
    """Write the layout to ``argv[0]`` (default: the shipped file)."""
    argv = sys.argv[1:] if argv is None else argv
    target = Path(argv[0]) if argv else SHIPPED
    target.write_text(build_layout())
    print(target)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
