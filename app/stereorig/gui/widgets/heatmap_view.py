"""HeatmapView: where board corners have been seen in one camera's image."""

from __future__ import annotations

import cv2
import numpy as np

from stereorig.gui.widgets.image_pane import ImagePane


class HeatmapView(ImagePane):
    def __init__(self, title: str, parent=None):
        super().__init__(title, parent)
        self.setMinimumHeight(120)

    def set_counts(self, counts: np.ndarray, image_size):
        w, h = image_size
        norm = counts / max(1.0, float(counts.max()))
        u8 = (255 * np.sqrt(norm)).astype(np.uint8)
        big = cv2.resize(u8, (w // 2, h // 2), interpolation=cv2.INTER_NEAREST)
        col = cv2.applyColorMap(big, cv2.COLORMAP_INFERNO)
        col[big == 0] = (40, 40, 40)
        self.set_image(col)
