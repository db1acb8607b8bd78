"""The experiment layer: training runs and their result folders, sweeps on a process pool or
Dask, their archives, and the reproduction report."""
