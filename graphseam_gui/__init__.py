"""The GraphSeam desktop app (Qt). Everything that imports Qt or pyvista lives in this package."""
