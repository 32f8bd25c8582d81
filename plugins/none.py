"""`none`: a detector that finds nothing, for runs whose tracks come from annotations."""

from traffic3d.core.hooks import hookimpl


class NoDetector:
    """Returns no detection; pair it with a tracker that reads annotated tracks (`kpf_tracks`)."""

    name = "none"

    def __init__(self, config):
        pass

    @hookimpl
    def traffic3d_detect(self, frame, image):
        return []


traffic3d_plugin = NoDetector
