"""One episode: a scene, the detector call, the executor and the judge.

- :mod:`~simbench.harness.episode`: scene runtime, observation, the attempt loop of one episode;
- :mod:`~simbench.harness.detector_call`: one guarded ``detect()`` call (timeout, validation);
- :mod:`~simbench.harness.judge`: an executed grasp -> its outcome label;
- :mod:`~simbench.harness.video`, :mod:`~simbench.harness.scene_export`: seeing an episode.
"""
