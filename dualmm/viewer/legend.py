"""The legend of the 3D replay: what each colour of the overlays stands for, as an HTML box."""

from __future__ import annotations

import html
from collections.abc import Mapping

__all__ = ["LEGEND", "legend_html", "with_legend"]

LEGEND = {
    "desired": "desired path and point of interest",
    "actual": "actual path and point of interest",
    "tool1": "path of tool 1",
    "tool2": "path of tool 2",
    "carried": "carried object",
    "segment": "formation segment p1–p2",
}
"""The label of each overlay colour of :data:`dualmm.viewer.visualizer.COLORS`."""


def legend_html(colors: Mapping[str, int]) -> str:
    """A fixed box in the page's top-right corner: a swatch of each colour (0xRRGGBB) and its
    :data:`LEGEND` label."""
    rows = "".join(
        f'<div><span style="display:inline-block;width:1.6em;height:0.35em;margin-right:0.5em;'
        f'vertical-align:middle;background:#{colors[name]:06x}"></span>{html.escape(label)}</div>'
        for name, label in LEGEND.items()
        if name in colors
    )
    return (
        '<div id="dualmm-legend" style="position:fixed;bottom:12px;left:12px;z-index:10;'
        "background:rgba(255,255,255,0.85);padding:6px 10px;border-radius:4px;"
        f'font:12px sans-serif;color:#222">{rows}</div>'
    )


def with_legend(page: str, colors: Mapping[str, int]) -> str:
    """``page`` (an HTML document) with :func:`legend_html` added at the end of its body."""
    box = legend_html(colors)
    at = page.rfind("</body>")
    return page + box if at < 0 else page[:at] + box + page[at:]
