"""Undo/redo of the measurement store's changes (QUndoStack commands). Each redo and
undo is itself one committed store transaction."""

from qgis.PyQt.QtCore import QCoreApplication
from qgis.PyQt.QtWidgets import QUndoCommand


def tr(text):
    return QCoreApplication.translate("ThreeLine", text)


class StoreCommand(QUndoCommand):
    """Set the store's measurement of ``key`` (strip, point, channel) to ``new``
    (a Measurement, or None to delete); undo restores what was there."""

    def __init__(self, store, key, new, text, on_change=None):
        super().__init__(text)
        self.store = store
        self.key = key
        self.new = new
        self.old = store.get(*key)
        self.on_change = on_change

    def _set(self, m):
        if m is None:
            self.store.delete(*self.key)
        else:
            self.store.put(m)
        if self.on_change is not None:
            self.on_change(self.key)

    def redo(self):
        self._set(self.new)

    def undo(self):
        self._set(self.old)


def put_command(store, m, on_change=None):
    return StoreCommand(store, m.key, m, tr("measure {0} in {1}").format(m.point_id, m.channel), on_change)


def delete_command(store, key, on_change=None):
    return StoreCommand(store, key, None, tr("delete {0} in {1}").format(key[1], key[2]), on_change)
