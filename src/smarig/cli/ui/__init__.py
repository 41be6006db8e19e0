"""Operator UI of ``smarig run`` and ``smarig ports``: the live status views
(:mod:`.status`), the live plot (:mod:`.liveplot`, its drawing process runs as
``python -m smarig.cli.ui.liveplot``), the progress estimate from the controller's
plan (:mod:`.plan`) and the serial port scan (:mod:`.portscan`). They read the
runner's snapshots and the recipe only; nothing here is imported by the core."""
