"""The safety layer: a supervisor beside the tracker that stops the rig before the contact it predicts.

Apart from the controller, as Nav2's collision monitor is: it reads the measurements, the command and the tracker's
prediction, and may replace the command with a stop. What counts as contact is still the plant's to say.
"""

from stack.core.records import Stop
from stack.safety.layer import SafetyLayer, Verdict
from stack.safety.pose_filter import CarriedMean

__all__ = ["CarriedMean", "SafetyLayer", "Stop", "Verdict"]
