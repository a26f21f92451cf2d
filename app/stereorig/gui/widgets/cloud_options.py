"""CloudOptions: the Depth step's "Cloud" box: depth cut, decimation, point size, x and y crops,
how often the 3D view takes a new cloud, and whether it is shown. It sets them on the live
loop's depth job and on the 3D view itself."""

from __future__ import annotations

from PySide6 import QtWidgets

from stereorig.core.depth.display import DRAW_POINTS


class CloudOptions(QtWidgets.QGroupBox):
    def __init__(self, *, job, cloud, parent=None):
        super().__init__("Cloud", parent)
        self.job, self.cloud = job, cloud
        cf = QtWidgets.QFormLayout(self)
        self.max_depth = QtWidgets.QDoubleSpinBox(minimum=0.2, maximum=50, value=5.0, suffix=" m")
        self.step = QtWidgets.QSpinBox(minimum=1, maximum=16, value=2)
        self.step.setToolTip(
            "Every n-th pixel's point in the cloud. The 3D view draws at most about "
            f"{DRAW_POINTS} points (on a coarser grid when there would be more), as software "
            "OpenGL draws each one; a saved scene's cloud has every pixel's point."
        )
        self.point_size = QtWidgets.QDoubleSpinBox(minimum=0.5, maximum=10, value=2, singleStep=0.5)
        self.x_crop = QtWidgets.QDoubleSpinBox(minimum=0, maximum=50, value=0, suffix=" m")
        self.x_crop.setSpecialValueText("no x crop")
        self.y_crop = QtWidgets.QDoubleSpinBox(minimum=0, maximum=50, value=0, suffix=" m")
        self.y_crop.setSpecialValueText("no y crop")
        self.cloud_rate = QtWidgets.QSpinBox(minimum=1, maximum=30, value=10, suffix=" Hz")
        self.cloud_rate.setToolTip(
            "How often the 3D view takes a new cloud. Under software OpenGL each redraw costs CPU the "
            "matcher needs. Measured on 2 cores, 30 fps source at 640x360: at 10 Hz 0-15 % of the "
            "frames went unmatched over 15 runs (0-3 % in 11); redrawing every frame, 11 % in one run."
        )
        self.show_cloud = QtWidgets.QCheckBox("Show the 3D view", checked=True)
        self.show_cloud.toggled.connect(cloud.setVisible)
        self.show_cloud.toggled.connect(lambda *_: self._cloud_rate_changed())
        self.cloud_rate.valueChanged.connect(lambda *_: self._cloud_rate_changed())
        cf.addRow("Depth cut", self.max_depth)
        cf.addRow("Decimation", self.step)
        cf.addRow("Point size", self.point_size)
        cf.addRow("x crop (±)", self.x_crop)
        cf.addRow("y crop (±)", self.y_crop)
        cf.addRow("3D refresh", self.cloud_rate)
        cf.addRow(self.show_cloud)
        for w in (self.max_depth, self.step, self.x_crop, self.y_crop):
            w.valueChanged.connect(lambda *_: self._options_changed())
        self.point_size.valueChanged.connect(lambda v: setattr(cloud, "point_size", v))
        self._options_changed()
        self._cloud_rate_changed()

    def _options_changed(self):
        xr = (-self.x_crop.value(), self.x_crop.value()) if self.x_crop.value() else None
        yr = (-self.y_crop.value(), self.y_crop.value()) if self.y_crop.value() else None
        self.job.set_options(
            max_depth_m=self.max_depth.value(),
            cloud_step=self.step.value(),
            make_cloud=True,
            x_range_m=xr,
            y_range_m=yr,
        )

    def _cloud_rate_changed(self):
        self.job.set_cloud_rate(self.cloud_rate.value() if self.show_cloud.isChecked() else 0)

    def settings(self) -> dict:
        return {
            "max_depth": self.max_depth.value(),
            "step": self.step.value(),
            "point_size": self.point_size.value(),
            "cloud_rate": self.cloud_rate.value(),
            "show_cloud": self.show_cloud.isChecked(),
        }

    def restore(self, s: dict):
        for key, w in (("max_depth", self.max_depth), ("point_size", self.point_size)):
            if isinstance(s.get(key), (int, float)):
                w.setValue(float(s[key]))
        for key, w in (("step", self.step), ("cloud_rate", self.cloud_rate)):
            if isinstance(s.get(key), int):
                w.setValue(s[key])
        if isinstance(s.get("show_cloud"), bool):
            self.show_cloud.setChecked(s["show_cloud"])
