"""Screenshot a replay page in headless Chromium and count the arm's pixels in its 3D pane.

    python experiments/view_replay.py results/t2 --html results/viewer/table2_trial.html --no-open
    python experiments/view_screenshot.py results/viewer/table2_trial.html results/viewer/table2_trial.png --t 5

Needs Chromium on PATH (Debian: ``apt-get install chromium``); WebGL runs in software (swiftshader).
"""

import argparse

from qpsoft.viz.scene import ARM_COLOUR
from qpsoft.viz.snapshot import colour_pixels, screenshot

SIDE_PANEL_PX = 500  # width of the page's side panel (curves), right of the 3D pane

if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("page", help="the replay page (HTML)")
    p.add_argument("png", help="where to write the screenshot")
    p.add_argument("--t", type=float, default=None, help="slider time [s] to show (default: the start)")
    p.add_argument("--size", type=int, nargs=2, default=(1200, 800), help="window width and height [px]")
    a = p.parse_args()
    png = screenshot(a.page, a.png, a.t, tuple(a.size))
    n = colour_pixels(png, ARM_COLOUR, (0, 0, a.size[0] - SIDE_PANEL_PX, a.size[1]))
    print(f"wrote {png}; {n} pixels of the arm's colour in the 3D pane")
