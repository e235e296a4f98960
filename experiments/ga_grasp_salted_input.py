from simbench.detectors.ga_grasp.detector import GAGraspDetector


class Salted(GAGraspDetector):
    """Experiment only: same detector, another point-sampling stream (noise floor)."""
    def __init__(self, salt: int = 1, **kw):
        self.salt = salt
        super().__init__(**kw)
    def reset(self, seed: int) -> None:
        super().reset(seed + 7919 * getattr(self, "salt", 0))
