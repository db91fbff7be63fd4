"""Headless chromium for the viewer tests: the system browser driven by Playwright, pixel helpers.

Never ``playwright install``: the browser is Debian's ``chromium`` (``apt-get install chromium``).
Where it is missing the browser tests are skipped — except under CI (``CI=true``), where that is
a failure: these tests must run there.
"""

from __future__ import annotations

import colorsys
import io
import os
import shutil
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest

ARTIFACTS = Path(__file__).parent / "artifacts"
"""Screenshots of the browser tests (gitignored; CI keeps them as artifacts)."""

CHROMIUM_FLAGS = [
    "--no-sandbox",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-quic",
    "--enable-unsafe-swiftshader",  # WebGL 2 on the CPU (SwiftShader): no GPU here or in CI
]
"""Flags that work in this sandbox; Playwright adds --headless and a fresh --user-data-dir."""

VIEWPORT = {"width": 960, "height": 720}


def chromium_path() -> str:
    """The system chromium; skips the test where there is none, fails under CI."""
    for candidate in ("/usr/bin/chromium", shutil.which("chromium"), shutil.which("chromium-browser")):
        if candidate and Path(candidate).is_file():
            return candidate
    message = "no chromium found (apt-get install -y chromium)"
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(f"{message}: the browser tests must run in CI", pytrace=False)
    pytest.skip(message)


def launch() -> Iterator[object]:
    """Yield a Playwright ``Browser`` on the system chromium (for a fixture)."""
    executable = chromium_path()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=executable, args=CHROMIUM_FLAGS)
        try:
            yield browser
        finally:
            browser.close()


def robot_mesh_count_js(root: str = "dualmm/robot/visuals") -> str:
    """JavaScript (a function of no argument) counting the three.js meshes under a scene node of
    meshcat's global ``viewer``; -1 before the viewer exists."""
    path = ["meshcat", *root.split("/")]
    return f"""() => {{
        if (typeof viewer === "undefined") return -1;
        let count = 0;
        viewer.scene_tree.find({path!r}).object.traverse(o => {{ if (o.isMesh) count += 1; }});
        return count;
    }}"""


def next_frames(page: object) -> None:
    """Let the page render: wait for two animation frames."""
    page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")  # type: ignore[attr-defined]


def screenshot(page: object, name: str) -> npt.NDArray[np.uint8]:
    """Screenshot of the page as an (H, W, 3) RGB array, also saved as ``artifacts/<name>.png``."""
    from PIL import Image

    next_frames(page)
    ARTIFACTS.mkdir(exist_ok=True)
    png = page.screenshot(path=str(ARTIFACTS / f"{name}.png"))  # type: ignore[attr-defined]
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


def changed_fraction(a: npt.NDArray[np.uint8], b: npt.NDArray[np.uint8], tolerance: int = 24) -> float:
    """Fraction of pixels whose colour differs by more than ``tolerance`` (max over RGB, 0–255)."""
    difference = np.abs(a.astype(np.int16) - b.astype(np.int16)).max(axis=2)
    return float(np.mean(difference > tolerance))


def hue_pixels(
    image: npt.NDArray[np.uint8], color: int, hue_tolerance: float = 12.0, min_saturation: float = 0.45
) -> int:
    """Number of pixels of the hue of ``color`` (0xRRGGBB) within ``hue_tolerance`` degrees, and
    saturated (lighting changes brightness, not hue): the pixels of one overlay in a screenshot."""
    rgb = np.array([(color >> 16) & 255, (color >> 8) & 255, color & 255]) / 255.0
    target = colorsys.rgb_to_hsv(*rgb)[0] * 360.0
    pixels = image.reshape(-1, 3).astype(np.float64) / 255.0
    high, low = pixels.max(axis=1), pixels.min(axis=1)
    saturation = np.where(high > 0, (high - low) / np.maximum(high, 1e-12), 0.0)
    hue = _hue_degrees(pixels, high, low)
    distance = np.abs((hue - target + 180.0) % 360.0 - 180.0)
    return int(
        np.count_nonzero((distance <= hue_tolerance) & (saturation >= min_saturation) & (high >= 0.25))
    )


def _hue_degrees(
    pixels: npt.NDArray[np.float64], high: npt.NDArray[np.float64], low: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    r, g, b = pixels.T
    span = np.maximum(high - low, 1e-12)
    hue = np.where(
        high == r, ((g - b) / span) % 6.0, np.where(high == g, (b - r) / span + 2.0, (r - g) / span + 4.0)
    )
    return 60.0 * hue
