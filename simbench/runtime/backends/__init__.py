"""Worker pools behind the scheduler: :mod:`local` (processes on this machine) and :mod:`ray`."""
