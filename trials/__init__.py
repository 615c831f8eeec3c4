"""The trial layer: scenarios flown by the whole autopilot stack, metrics, reports, plots and the
``usv-sim`` command.  The top floor: it may import every package; nothing imports it."""
