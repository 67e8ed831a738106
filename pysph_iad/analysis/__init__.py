"""What people look at: kernel-rendered pictures of snapshots, the figures of runs (profiles
against the exact solutions, diagnostics) and the renderer itself."""
