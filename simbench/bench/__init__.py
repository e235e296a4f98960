"""``simbench bench``: measured cost of the pipeline's parts (frames) and of whole runs (run)."""
