"""What the detectors share: the background model, letterboxing, non-maximum suppression."""
