"""The attitude correction of each strip over time (roll, pitch, heading; the last
adjustment's corrected minus stored trajectory), a matplotlib figure in the dock
(object API: Figure + the Qt canvas, never pyplot). The series comes from core."""

import numpy as np
from matplotlib.figure import Figure
from qgis.PyQt.QtCore import QCoreApplication
from qgis.PyQt.QtWidgets import QLabel, QVBoxLayout, QWidget

try:  # matplotlib >= 3.5 picks PyQt5 or Qt6 itself
    from matplotlib.backends.backend_qtagg import FigureCanvasQTAgg
except ImportError:  # pragma: no cover
    from matplotlib.backends.backend_qt5agg import FigureCanvasQTAgg


def tr(text):
    return QCoreApplication.translate("ThreeLine", text)


class AttitudePlot(QWidget):
    def __init__(self, parent=None):
        super().__init__(parent)
        self.figure = Figure(figsize=(6, 2.4), dpi=90)
        self.canvas = FigureCanvasQTAgg(self.figure)
        self.note = QLabel(tr("Run or load an adjustment to see the attitude correction"), self)
        lay = QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        lay.addWidget(self.note)
        lay.addWidget(self.canvas, 1)
        self.series = {}

    def show_adjustment(self, session, folder):
        """Every strip's correction (deg) against time from its first scan line; the
        figure is drawn when the plot is shown (matplotlib takes ~0.3 s a figure).
        Returns {strip: max |correction| roll, pitch, heading deg}."""
        self.series = {}
        for s in session.strip_names:
            ser = session.attitude_series(folder, s)
            if ser is not None:
                self.series[s] = ser
        self._folder = folder
        self._dirty = True
        if self.isVisible():
            self.draw()
        return {s: np.abs(v["correction_deg"]).max(axis=0) for s, v in self.series.items()}

    def showEvent(self, event):  # noqa: N802 (Qt API)
        super().showEvent(event)
        if getattr(self, "_dirty", False):
            self.draw()

    def draw(self):
        self._dirty = False
        self.figure.clear()
        ax = self.figure.add_subplot(1, 1, 1)
        for s, ser in self.series.items():
            t = ser["time"] - ser["time"][0]
            for k, (name, style) in enumerate((("roll", "-"), ("pitch", "--"), ("heading", ":"))):
                ax.plot(t, ser["correction_deg"][:, k], style, label=f"{s} {name}")
        ax.set_xlabel(tr("time from the strip's first line (s)"))
        ax.set_ylabel(tr("correction (deg)"))
        ax.grid(True, alpha=0.3)
        if self.series:
            ax.legend(fontsize=7, ncol=3)
            self.note.setText(tr("Attitude correction of the adjustment {0}").format(self._folder))
        else:
            self.note.setText(tr("The adjustment holds no corrected trajectory of these strips"))
        self.figure.tight_layout()
        self.canvas.draw_idle()
