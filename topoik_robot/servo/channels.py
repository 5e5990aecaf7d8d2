"""The anatomical channels a pose map produces and a servo map consumes: names and order.

Channels are radians; positive means the same anatomical motion on both sides:

=====================  ===========================================================
``?shoulder.pitch``    flexion: upper arm swings forward (0 = hanging down)
``?shoulder.roll``     abduction: upper arm swings sideways away from the body
``?elbow.flex``        angle between upper arm and forearm (0 = straight)
``?hip.yaw``           external rotation of the thigh (toes out)
``?hip.roll``          abduction of the thigh
``?hip.pitch``         flexion: thigh forward (0 = vertical)
``?knee.flex``         knee flexion (shin backward, 0 = straight)
``?ankle.pitch``       dorsiflexion (toes up)
``?ankle.roll``        eversion (sole turned outward)
``head.pan``           head turned to the left
``head.tilt``          head tilted up
=====================  ===========================================================

``?`` is ``r`` or ``l``.
"""

from __future__ import annotations

SIDES = ("r", "l")

ARM_CHANNELS = ("shoulder.pitch", "shoulder.roll", "elbow.flex")
LEG_CHANNELS = ("hip.yaw", "hip.roll", "hip.pitch", "knee.flex", "ankle.pitch", "ankle.roll")
HEAD_CHANNELS = ("head.pan", "head.tilt")

#: Every retarget channel, in the column order of
#: :meth:`~.pose_map.Retargeter.motion_channels`.
CHANNELS: tuple[str, ...] = (
    tuple(f"{s}{c}" for s in SIDES for c in ARM_CHANNELS)
    + tuple(f"{s}{c}" for s in SIDES for c in LEG_CHANNELS)
    + HEAD_CHANNELS
)
CHANNEL_INDEX = {c: i for i, c in enumerate(CHANNELS)}
