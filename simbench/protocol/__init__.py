"""The detector protocol: detectors in their own process and environment (docs/protocol.md).

- :mod:`~simbench.protocol.wire`: the format and the detector-side server, one file with numpy
  and the standard library only, copyable into any environment;
- :mod:`~simbench.protocol.remote`: the harness side, ``exec:`` and ``remote:`` detectors;
- :mod:`~simbench.protocol.host`: any registry detector served over the protocol
  (``simbench serve-detector``, ``--sealed``).
"""
