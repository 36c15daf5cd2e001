"""Screenshots of a replay page in headless Chromium (software WebGL), and a count of the pixels of
one colour in them, to check that the scene is drawn."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np

from ..errors import InputError

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome")
#: Darkest shading of a colour still counted (fraction of its brightness): the scene's lights scale a
#: surface's colour by its angle to them, so pixels are compared by the colour's direction.
SHADE_MIN = 0.35


def find_chromium() -> str | None:
    """The path of a Chromium executable on PATH, or None."""
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


def screenshot(page: str | Path, png: str | Path, t_s: float | None = None, size: tuple[int, int] = (1200, 800),
               timeout_s: float = 120.0) -> Path:
    """Render ``page`` (at time ``t_s`` [s] of its slider; None: the start) to ``png``.

    Raises:
        InputError: no Chromium on PATH, or it wrote no image.
    """
    exe = find_chromium()
    if exe is None:
        raise InputError(f"no Chromium on PATH (looked for {', '.join(CHROMIUM_NAMES)})")
    png = Path(png).resolve()
    png.parent.mkdir(parents=True, exist_ok=True)
    url = Path(page).resolve().as_uri() + (f"#t={t_s:g}" if t_s is not None else "")
    # swiftshader: WebGL in software, so the page renders without a GPU; the virtual time budget
    # lets the page's scripts and first frames finish before the capture
    cmd = [exe, "--headless", "--no-sandbox", "--use-gl=swiftshader", "--enable-unsafe-swiftshader",
           "--virtual-time-budget=4000", f"--screenshot={png}", f"--window-size={size[0]},{size[1]}", url]
    subprocess.run(cmd, capture_output=True, timeout=timeout_s, check=False)
    if not png.is_file():
        raise InputError(f"Chromium wrote no screenshot of {page}")
    return png


def colour_pixels(png: str | Path, colour: int, region: tuple[int, int, int, int] | None = None,
                  tol: float = 0.12) -> int:
    """How many pixels :func:`colour_mask` finds."""
    return int(np.count_nonzero(colour_mask(png, colour, region, tol)))


def colour_mask(png: str | Path, colour: int, region: tuple[int, int, int, int] | None = None,
                tol: float = 0.12) -> np.ndarray:
    """Pixels of ``png`` (in ``region`` = (x0, y0, x1, y1), None: all) whose colour is ``colour``
    (0xRRGGBB) shaded by a factor in [SHADE_MIN, 1]: their channels, divided by the brightest, are
    within ``tol`` of the colour's. A boolean (rows, columns) array."""
    import matplotlib.image as mpimg

    img = mpimg.imread(str(png))[..., :3].astype(float)
    if region is not None:
        x0, y0, x1, y1 = region
        img = img[y0:y1, x0:x1]
    ref = np.array([(colour >> 16) & 255, (colour >> 8) & 255, colour & 255], dtype=float) / 255.0
    peak = img.max(axis=-1, keepdims=True)
    ok = peak[..., 0] >= SHADE_MIN * ref.max()
    ratio = np.where(peak > 0, img / np.maximum(peak, 1e-9), 0.0)
    close = np.all(np.abs(ratio - ref / ref.max()) <= tol, axis=-1)
    return ok & close
