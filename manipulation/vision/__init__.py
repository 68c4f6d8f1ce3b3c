"""Vision: fiducial markers (``markers.py``), pinhole intrinsics (``camera.py``), marker
detection and pose (``detection.py``) and the per-marker filter with its lost-marker
policy (``filter.py``). Images come from any source (the simulator's cameras in
``manipulation.simulation``); nothing here imports MuJoCo."""

from manipulation.vision.camera import Intrinsics
from manipulation.vision.detection import MarkerDetector, MarkerObservation
from manipulation.vision.filter import Estimate, FilterSettings, MarkerLost, PoseFilter

__all__ = ["Estimate", "FilterSettings", "Intrinsics", "MarkerDetector", "MarkerLost", "MarkerObservation", "PoseFilter"]
