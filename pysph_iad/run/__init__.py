"""A run: the driver (set-up or restart, steps, snapshots, diagnostics, progress), its
pre-checks (memory, a running writer) and the energy guard."""
