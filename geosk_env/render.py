"""Longitude–latitude trace inside the station-keeping window (like Ikenaga et al. 2017 Fig. 7), with matplotlib."""
from __future__ import annotations

import numpy as np

from .config import GeoSKConfig


class WindowTraceRenderer:
    """Draws the trace of (longitude error, latitude error) [deg] and the window box."""

    def __init__(self, config: GeoSKConfig, human: bool = False, size_px: int = 480):
        import matplotlib

        if not human:
            matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt

        self._plt = plt
        self.cfg = config
        self.human = human
        dpi = 100
        self.fig, self.ax = plt.subplots(figsize=(size_px / dpi, size_px / dpi), dpi=dpi)
        if human:
            plt.ion()
            self.fig.show()

    def draw(self, history: list[tuple[float, float]]) -> np.ndarray | None:
        w = self.cfg.window
        ax = self.ax
        ax.clear()
        lon0, lat0 = self.cfg.station_lon_deg, self.cfg.station_lat_deg
        hx, hy = w.lon_halfwidth_deg, w.lat_halfwidth_deg
        ax.plot([lon0 - hx, lon0 + hx, lon0 + hx, lon0 - hx, lon0 - hx],
                [lat0 - hy, lat0 - hy, lat0 + hy, lat0 + hy, lat0 - hy], "r-", lw=1.2, label="window")
        if history:
            h = np.asarray(history)
            ax.plot(lon0 + h[:, 0], lat0 + h[:, 1], "b-", lw=0.6)
            ax.plot(lon0 + h[-1, 0], lat0 + h[-1, 1], "bo", ms=3)
        ax.set_xlim(lon0 - 1.5 * hx, lon0 + 1.5 * hx)
        ax.set_ylim(lat0 - 1.5 * hy, lat0 + 1.5 * hy)
        ax.set_xlabel("longitude [deg E]")
        ax.set_ylabel("latitude [deg N]")
        ax.set_title(f"GeoSK-v0: {len(history) - 1} steps")
        ax.grid(True, lw=0.3)
        self.fig.tight_layout()
        self.fig.canvas.draw()
        if self.human:
            self._plt.pause(0.001)
            return None
        buf = np.asarray(self.fig.canvas.buffer_rgba())
        return buf[..., :3].copy()

    def close(self) -> None:
        self._plt.close(self.fig)
