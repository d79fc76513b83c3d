"""A studio's whole library in one batch: one Ray task per asset (load, predict, post-process, unwrap, export,
report) through the one pipeline (``core.pipeline.run``), a SQLite manifest that makes a rerun skip what is done and
redo what changed, and a summary (JSON, CSV and an HTML page with a distortion-coloured thumbnail of every UV map).

    assets      the inputs: mesh files, their names in the output folder, their hashes, the output layout
    manifest    the SQLite manifest (``DIR/manifest.sqlite``): one row per asset, one per run
    worker      one worker's state (the model, loaded once) and one asset's task; Ray-free, so it runs anywhere
    thumbnail   a UV map as a PNG (numpy and zlib), faces coloured by area distortion
    summary     ``summary.json``, ``summary.csv`` and ``summary.html`` (sortable, with the thumbnails)
    scheduler   the actor pool on Ray: one task in flight per actor, retries, timeouts, lost workers
    runner      the driver: ``run_batch`` (plan, Ray in-process or an existing cluster, schedule, summary)

May import: the base modules of ``core``, ``core.io``, ``core.pipeline``, ``core.learn``, ``core.seams``,
``core.uv``; Ray (the optional ``batch`` extra) and torch only inside functions, so importing the package (and
``graphseam --help``) loads neither. Never Qt, pyvista, ``core.data``, ``core.cli`` or ``graphseam_gui``.
"""
