"""Perception: COCO-17 keypoints -> box -> SORT -> centre C -> depth -> person in the map frame.

Nothing here imports the simulator; the simulator's ``keypoints`` mode feeds synthetic frames to
:class:`~rldwa.perception.pipeline.PersonLocalizer`, a robot would feed a pose estimator's output.
"""

from rldwa.perception.keypoints import Keypoints, bbox_from_keypoints, centre_point
from rldwa.perception.pipeline import PersonLocalizer
from rldwa.perception.sort import SortTracker

__all__ = ["Keypoints", "PersonLocalizer", "SortTracker", "bbox_from_keypoints", "centre_point"]
