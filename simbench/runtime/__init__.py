"""Many episodes: the run driver, scheduling, worker processes and the crash-safe store.

- :mod:`~simbench.runtime.run`: ``simbench run`` end to end (configuration, manifest, report);
- :mod:`~simbench.runtime.scheduler`: which episode goes to which worker, faults, restarts;
- :mod:`~simbench.runtime.backends`: local processes or a Ray cluster;
- :mod:`~simbench.runtime.worker`: a process that runs episodes;
- :mod:`~simbench.runtime.store`: append-only, resumable results on disk;
- :mod:`~simbench.runtime.progress`: the live progress display.
"""
