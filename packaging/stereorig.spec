# PyInstaller spec: one-folder build of stereorig (window + command line in one executable).
# Build with: bash packaging/build.sh   (output: dist/stereorig/)
import os
from pathlib import Path

from PyInstaller.utils.hooks import collect_submodules

ROOT = Path(SPECPATH).parent

hidden = (
    collect_submodules("stereorig")
    + collect_submodules("pyqtgraph.opengl")
    + ["OpenGL.platform.glx", "OpenGL.platform.egl", "OpenGL.arrays.numpymodule", "OpenGL.arrays.ctypesarrays",
       "plyfile", "reportlab.graphics.barcode", "cv2_enumerate_cameras", "psutil", "superqt.utils._qthreading"]
)

a = Analysis(
    [str(ROOT / "packaging" / "launcher.py")],
    pathex=[str(ROOT / "app")],
    datas=[(str(ROOT / "resources"), "stereorig/resources")],
    hiddenimports=hidden,
    excludes=[
        "tkinter", "matplotlib", "IPython", "PyQt5", "PyQt6", "pytest", "hypothesis", "pytestqt",
        "PySide6.QtWebEngineCore", "PySide6.QtWebEngineWidgets", "PySide6.QtQuick", "PySide6.QtQml",
        "PySide6.Qt3DCore", "PySide6.QtMultimedia", "PySide6.QtCharts", "PySide6.QtDataVisualization",
        "pyqtgraph.examples", "pyqtgraph.jupyter",
    ],
    noarchive=False,
)
pyz = PYZ(a.pure)
exe = EXE(pyz, a.scripts, [], exclude_binaries=True, name="stereorig", console=True,
          icon=str(ROOT / "packaging" / "stereorig.ico") if os.name == "nt" and (ROOT / "packaging" / "stereorig.ico").exists() else None)
coll = COLLECT(exe, a.binaries, a.datas, strip=False, upx=False, name="stereorig")
