"""Numbers from records: rates and intervals, reports, the CI gate, paired comparison, AP.

- :mod:`~simbench.evaluation.metrics`: success, completion, declutter, Wilson and bootstrap
  intervals;
- :mod:`~simbench.evaluation.breakdown`: outcome / material / hit tables;
- :mod:`~simbench.evaluation.report`: Table-4-style reports (md, csv, tex, html);
- :mod:`~simbench.evaluation.gate`: ``simbench baseline`` / ``simbench check``;
- :mod:`~simbench.evaluation.compare`: ``simbench compare``, paired tests of two runs;
- :mod:`~simbench.evaluation.ap`: GraspNet-style AP of a detector on a dataset.
"""
