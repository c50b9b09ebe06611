"""One look for every 3-D path plot: equal scale on the three axes, the same view, few ticks."""

from __future__ import annotations

import numpy as np
from matplotlib.ticker import MaxNLocator


def set_equal_3d(ax3, lo: np.ndarray, hi: np.ndarray) -> None:
    """Frame the box [lo, hi] (3 values each) in a cube, so 1 m is as long on every axis."""
    span = max(float(np.max(hi - lo)), 1.0) * 1.05
    mid = 0.5 * (lo + hi)
    ax3.set_xlim(mid[0] - span / 2, mid[0] + span / 2)
    ax3.set_ylim(mid[1] - span / 2, mid[1] + span / 2)
    ax3.set_zlim(mid[2] - span / 2, mid[2] + span / 2)
    ax3.set_box_aspect((1.0, 1.0, 1.0), zoom=0.88)
    ax3.view_init(elev=25, azim=-60)
    for axis in (ax3.xaxis, ax3.yaxis, ax3.zaxis):
        axis.set_major_locator(MaxNLocator(5))
