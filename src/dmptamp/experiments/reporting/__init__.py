"""What an experiment shows: the training figures (`figures`), the figures of runs (`run_figures`) and the
self-contained HTML report of a run directory (`report`)."""
