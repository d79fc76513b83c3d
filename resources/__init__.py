"""Data files shipped with GraphSeam (package data, so that a plain ``pip install .`` has them): the bundled
default seam model in ``models/default/`` and the app's first-launch character in ``first_launch/``. Code finds
them through :mod:`core.resources`, never by a path relative to the checkout."""
