"""The shapes the monitor can fit, by name: the shipped ones, shape or gains files
it is given, and in a replay the gains files the boats' logs name."""
from __future__ import annotations

from pathlib import Path

from onboard.formation.shapes import Shape, ShapeError, load_shape


class ShapeBook:
    def __init__(self, files: list[str | Path] = ()):
        self._shapes: dict[str, Shape | None] = {}
        for path in files:
            self.add_file(path)

    def add_file(self, path: str | Path) -> Shape:
        """A shape YAML or a gains file (JSON); ValueError with the reason."""
        path = Path(path)
        if path.suffix == ".json":
            from onboard.formation.gains_file import load_gains
            shape = load_gains(path).shape
        else:
            shape = load_shape(path)
        self._shapes[shape.name] = shape
        return shape

    def add_gains_file(self, path: str | Path | None) -> None:
        """A gains file a log names, when it is still there (a moved run may have lost it)."""
        if not path:
            return
        try:
            self.add_file(path)
        except (OSError, ValueError):
            pass

    def get(self, name: str | None) -> Shape | None:
        if name is None:
            return None
        if name not in self._shapes:
            try:
                self._shapes[name] = load_shape(name)
            except (ShapeError, OSError, ValueError):
                self._shapes[name] = None
        return self._shapes[name]
