"""``graphseam evaluate``: being written (placeholder so the CLI parser can be built)."""


def register(sub) -> None:
    pass
