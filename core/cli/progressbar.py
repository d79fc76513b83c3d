"""Progress bars on stderr for CLI commands, fed by :class:`core.progress.ProgressEvent`."""

from __future__ import annotations

import sys

from core.progress import ProgressEvent


class ProgressBar:
    """A progress callback that draws one tqdm bar per stage (quiet when stderr is not a terminal and
    ``force`` is off, so batch logs stay clean)."""

    def __init__(self, enabled: bool | None = None):
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self._bars: dict[str, object] = {}

    def __call__(self, event: ProgressEvent) -> None:
        if not self.enabled:
            return
        from tqdm import tqdm

        bar = self._bars.get(event.stage)
        if bar is None:
            bar = self._bars[event.stage] = tqdm(total=event.total, desc=event.stage, file=sys.stderr,
                                                 leave=True, dynamic_ncols=True)
        bar.total = event.total
        bar.n = event.done
        if event.metrics:
            bar.set_postfix({k: (f"{v:.4g}" if isinstance(v, float) else v) for k, v in event.metrics.items()},
                            refresh=False)
        bar.refresh()

    def close(self) -> None:
        for bar in self._bars.values():
            bar.close()
        self._bars.clear()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
