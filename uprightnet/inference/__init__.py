"""The one inference path: a photo (and optional intrinsics) in, a typed :class:`Estimate` out.

The Python API (:func:`estimate`, :class:`Estimator`), the CLI and ``evaluate`` all run
:meth:`Estimator.estimate`. Methods:

- ``network``: no lines: the up-vector network (:attr:`EstimatorConfig.model`; by default the
  pitch and roll regression ``real-lite0-reg``, or an UprightNet, whose solver works over its
  per-pixel maps), by default on the photo and its mirror image, with an optional second
  network's answer averaged in (:attr:`EstimatorConfig.mirror`, :attr:`EstimatorConfig.second_model`);
- ``lines``: line segments and vanishing points, no network (the classical baseline), with a weak
  level-camera prior so that an image without lines still gets a finite (flagged) answer;
- ``hybrid`` (default): the line fit of :mod:`uprightnet.lines.fit` with the network's up vector as
  its prior, in the same solver (where the lines leave it weak, the prior is the network method's
  answer and the fit is made again).

Intrinsics, in this order: ``K``; a focal length in pixels or a horizontal field of view (the
principal point at the image centre); the EXIF 35 mm-equivalent focal length; for ``lines`` and
``hybrid`` the focal length estimated from the segments (:mod:`uprightnet.lines.focal`); a default
field of view across the photo's long side (:attr:`EstimatorConfig.default_fov_deg`, also the
centre of the focal search's weak prior). ``Estimate.focal_source`` says which:
``given``, ``exif``, ``estimated`` or ``default``.

A photo taken sideways or upside down (without EXIF to say so) is told by the quarter-turn
classifier (:attr:`EstimatorConfig.orientation_model`) and the network's own orientation head (when
it has one) together, times a prior over the turns (:func:`combine_turn_probabilities`;
:func:`turn_decision` decides, after the classifier's glance, :func:`glance_decision`, has not
already found the photo upright): when one turn is sure enough, the estimate is made on the photo
turned upright and reported in the photo's own frame (``Estimate.turned``); where the orientation
reported is less likely than :attr:`EstimatorConfig.turn_doubt`, ``Estimate.orientation_doubt``
says so.

Convention: every pixel quantity (``K``, the horizon, the vanishing point, segments) is in the
caller's image, after EXIF orientation, with the centre of the top-left pixel at ``(0, 0)``.

The pieces: :mod:`~uprightnet.inference.config` (:class:`EstimatorConfig`, the single source of
the defaults), :mod:`~uprightnet.inference.result` (:class:`Estimate`),
:mod:`~uprightnet.inference.images` (any accepted image to RGB, the network's view of it, the
intrinsics given by the caller or EXIF), :mod:`~uprightnet.inference.turns` (the quarter-turn
decision, apart from any network), :mod:`~uprightnet.inference.networks` (the networks, loaded on
first use), :mod:`~uprightnet.inference.graphs` (whole networks on ONNX Runtime, without torch;
the helper threads), :mod:`~uprightnet.inference.runtime` (torch's side of ONNX Runtime: the
encoders of the other networks, and the export of graphs),
:mod:`~uprightnet.inference.estimator` (:class:`Estimator`, :func:`estimate`) and
:mod:`~uprightnet.inference.parallel` (many photos in worker processes, each running
:meth:`Estimator.estimate`).
"""

from uprightnet.data.images import ImageError
from uprightnet.inference.config import EstimatorConfig
from uprightnet.inference.estimator import Estimator, estimate
from uprightnet.inference.images import ImageLike, focal_from_35mm, input_intrinsics, prepare_image
from uprightnet.inference.result import Estimate
from uprightnet.inference.turns import (
    combine_turn_probabilities,
    glance_decision,
    square_views,
    turn_decision,
)
from uprightnet.methods import METHODS

__all__ = [
    "METHODS",
    "Estimate",
    "Estimator",
    "EstimatorConfig",
    "ImageError",
    "ImageLike",
    "combine_turn_probabilities",
    "estimate",
    "focal_from_35mm",
    "glance_decision",
    "input_intrinsics",
    "prepare_image",
    "square_views",
    "turn_decision",
]
