"""The experiment layer: training runs and their result folders (later: sweeps, reports)."""
