"""Checking a controller program against the robot and, optionally, the CL points it came from.

:func:`check_program` re-reads a JBI, LS or KRL program (robopp's own or another post-processor's,
following its CALLs) with its emitter's reader (:mod:`robopp.verify`), recomputes every pose by
forward kinematics and measures:

- deviation from the CL points (when a toolpath is given): point by point when the counts
  agree, else each program point against the nearest segment of the CL polyline
  (:mod:`robopp.checking.match`);
- joint-limit margins [rad] per joint;
- wrist and elbow singularity proximity (:func:`robopp.robot.kinematics.wrist_singularity_measure`
  and ``elbow_singularity_measure``) against the floor, and the soft margins (notes);
- joint steps between neighbouring points of linear moves against :func:`robopp.limits.step_bound`;
- joint speeds when the program is replayed with its own speeds (:mod:`robopp.checking.replay`,
  through :func:`robopp.timing.replay_speeds`): a MOVL / ``L`` move at its TCP speed ``V`` along
  the straight chord takes ``length / V`` and each joint moves ``|Δq|`` in that time; a MOVJ /
  ``J`` move runs at ``VJ`` (fraction of every joint's limit);
- the TCP speed of linear moves against the profile's ``tcp_speed_max``, and (with a
  toolpath) against the CAM feed of their CL point;
- the path of every joint move (MOVJ / ``J``), sampled linearly in controller joint values
  (:func:`joint_sweeps`, :mod:`robopp.checking.sweeps`): how far the TCP leaves the straight
  segment between the end points and how far it goes below the lower one along the workpiece
  z axis (toward the part), and the largest joint change of the move;
- controller limits from the text itself: program names (length and characters), positions
  per program, and number formats (range and decimals of positions and speeds).

The limits are the planner's own (:class:`robopp.limits.Limits`, one definition): deviation
``position_tol`` and ``angle_tol``, widened to half a pulse (pulse programs) or half the last
printed digit (joint programs) through the Jacobian; a joint outside its limits; the wrist or
elbow closer to singular than ``singularity_floor``; a joint step of a linear move over
:func:`robopp.limits.step_bound` (+ :data:`robopp.limits.STEP_TOLERANCE`); speed ratio above
``speed_ratio``; a feed speed more than ``feed_excess`` above the CAM feed; a joint move
outside :func:`robopp.limits.rapid_corridor`. Poses inside the soft margins (joint limits,
wrist, elbow) are not violations: the notes name them.

:func:`plot_check` draws deviation, margins, singularity measures and speed ratios along
the path (:mod:`robopp.checking.plot`). The result (:mod:`robopp.checking.report`) serialises
with :meth:`CheckResult.to_dict` for ``--report``.
"""

from robopp.checking.checker import check_program, check_program_summary
from robopp.checking.match import nearest_segment_deviation
from robopp.checking.plot import plot_check
from robopp.checking.report import CheckResult, CheckRow, CheckSummary
from robopp.checking.sweeps import JointSweeps, joint_sweeps

__all__ = ["CheckRow", "CheckResult", "CheckSummary", "JointSweeps", "check_program", "check_program_summary",
           "joint_sweeps", "nearest_segment_deviation", "plot_check"]
