"""Pose selection: the rotation γ about the tool axis and the IK branch at every CL point.

A 5-axis CL point fixes the tool tip and the tool axis; a 6-axis arm has one more freedom,
the rotation γ of the TCP frame about the tool axis, and up to eight IK branches for each γ.
:func:`select_poses` chooses both along the whole path.

TCP frame (docs/architecture.md, Frames)
----------------------------------------
``z = -axis`` (out of the tool into the work). At γ = 0 the x axis is the workpiece X axis
projected onto the plane normal to z (the workpiece Y axis where X is within 8° of z);
``y = z × x``; γ turns x and y about z (right hand). The flange then sits at
``T_base_flange = T_base_workpiece @ T_user_tcp @ inv(T_flange_tcp)``.

Objectives
----------
``"fixed"``
    γ constant (``gamma``) and one IK branch along each operation: of the branches that are
    feasible at every point of the operation, the one of the operation before, else the one
    nearest the middle of the joint ranges at its first point (the largest joint margins).
``"stiffness"`` (default)
    maximise the feed-direction stiffness H = 1 / ||C_xx r̂|| summed over the path
    (Eqs. 15–16 of "A Feed-Direction Stiffness Based Trajectory Optimization Method for a
    Milling Robot", C = J K⁻¹ Jᵀ), in its corrected form: not point by point, where γ may
    jump between neighbours, but along each move with dynamic programming (Viterbi) over a γ
    grid along the whole path (see Rapids), under the joint limits, the singularity floors,
    a bound on the joint step between neighbouring points and one on γ's (10° in a cut: no
    jumps), with small penalties on changes of γ; then a sub-grid refinement of γ. Its
    reference is :func:`path_optimum`, the exact optimum on every point without penalties:
    the penalties and the sampling are priced against it (``benchmarks/bench_redundancy.py``):
    the default penalties (0.3 per radian of γ, 0.1 per squared rate; turning by 5° must buy
    0.03 % more stiffness over 100 points) cost about 1 % of its mean H where min-rotation's
    10 and 2.5 cost 5 %.
``"stiffness-min"``
    the stiffest weakest point first, then the largest sum: a max-min dynamic programme on
    every point gives the weakest point's best H, and the summed one runs over the cells at
    least that stiff (the ``"stiffness"`` plan when its weakest point is as stiff).
``"min-rotation"``
    the least change of γ, starting as near ``gamma`` as the limits allow (what commercial
    robot-CAM tools do): the same dynamic programme with a zero objective.

Limits and margins
------------------
Every limit comes from :class:`robopp.limits.Limits`, the one ``robopp check`` applies. Hard:
the joint ranges, the wrist and elbow at least ``singularity_floor`` from singular, the joint
step (:func:`robopp.limits.step_bound`). Soft: the joint-limit, wrist and elbow margins are a
cost in the objective (:func:`robopp.limits.margin_cost`, up to one point's normalised
stiffness), so a path that can only pass inside a margin still converts — the timing slows
it where the joints bind, and a warning names the points and the closest value.

Rapids
------
The controller runs a rapid as a joint move (MOVJ / J): the joints interpolate linearly from
one pose to the next, and the TCP follows whatever curve that gives, not the straight line
the CAM system checked for collisions. So the path is one chain across its rapids: the
dynamic programme links the two ends of every rapid like neighbouring points (the same
rotation and smoothness penalties on γ, the joint-step bound per mm of travel), and a
one-point move (a retract or approach point between two rapids) is chosen with its
neighbours, never alone in the air. Candidates whose joint move swings far off the straight
segment (the midpoint more than 50 mm outside the corridor of
:func:`robopp.limits.rapid_corridor`) are excluded; the chosen chain's rapids are checked at
every sample of the joint interpolation and a failing transition is banned and the programme
run again while another chain remains. What is still outside the corridor afterwards gets
via points on the straight line (:func:`robopp.rapids.add_via_points`).

The IK branch is kept along the whole path: the robot changes configuration only where
the path ahead is infeasible on its branch (at any γ the chain can reach), and then at
the rapid before the move concerned, with a warning naming that rapid, the point that
forced it and the joint motion. Joints with 420° of range or more (J4 and J6, J3 of the
MH80) may run at ``q ± 2π``: their values are unwrapped along the path and shifted by whole
turns to lie inside the limits, nearest the pose before. A joint with a little more than one
turn (the LR Mate's J4, ±190°) is kept in the 360° window about the middle of its range.
Where the chosen γ winds such a joint further than its range holds (a contour whose feed
direction turns round the tool), the stretch is planned again with larger rotation penalties,
then with the joint held in one turn, then on another branch; where a stiffness plan still
winds it on every branch, that stretch is planned as ``"min-rotation"`` plans it, with a
warning.

For ``"fixed"`` the branch is kept from one operation to the next when it is feasible
there.

Speed, and plans that hold at every point
-----------------------------------------
The dynamic programme runs on samples of each move (every ``sample_spacing`` of path or
``sample_angle`` of tool-axis rotation or, for the stiffness objectives, of turn of the feed
direction — the stiffest γ turns with it — and both ends), with the joint-step bound summed
over the points between samples; γ is then interpolated to every point and the whole
path is checked point by point (limits, floors, joint steps). Where that check fails, the
points around each failure are solved again at full resolution with the window's ends
held, the window widening (4, 16, 64, … points each side, then the whole move) until it
holds; where that fails, the stretch is solved again on every point. A path is refused only
where a point has no feasible γ at all, or no chain keeps the step bound, and the message
names the point. Forward passes keep only small-integer backpointers.

Layout
------
- :mod:`~robopp.redundancy.problem`: TCP frames, the cell in the base frame, the evaluation of
  points × γ × IK branches (IK, limits, margins, H) and of the rapids' joint moves;
- :mod:`~robopp.redundancy.dp`: the dynamic programme over a chain of moves;
- :mod:`~robopp.redundancy.turns`: J4/J6 turns and the point-by-point check of a plan;
- :mod:`~robopp.redundancy.repair`: the repairs of a plan that fails that check;
- :mod:`~robopp.redundancy.messages`: why a point is infeasible, and the warnings;
- :mod:`~robopp.redundancy.plan`: :func:`select_poses`, :func:`path_optimum`, :func:`fixed_gamma_stiffness`,
  :class:`PoseSelection`;
- :mod:`~robopp.redundancy.report`: :func:`pose_table`, :func:`selection_summary`;
- :mod:`~robopp.redundancy.plot`: :func:`plot_gamma_map`.

References
----------
"A Feed-Direction Stiffness Based Trajectory Optimization Method for a Milling Robot",
Eqs. (13)–(16) and Fig. 6; the path-wide form replaces its point-by-point Eq. (16).
"""

from robopp.redundancy.dp import ROTATION_COST, SMOOTHNESS
from robopp.redundancy.messages import margin_incursions
from robopp.redundancy.plan import (MAX_GAMMA_STEP, OBJECTIVES, PoseSelection, fixed_gamma_stiffness, path_optimum,
                                    select_poses)
from robopp.redundancy.plot import plot_gamma_map
from robopp.redundancy.problem import feed_directions, tcp_rotation
from robopp.redundancy.report import pose_table, selection_summary

__all__ = ["OBJECTIVES", "PoseSelection", "select_poses", "path_optimum", "fixed_gamma_stiffness", "pose_table",
           "tcp_rotation", "feed_directions", "margin_incursions", "selection_summary", "plot_gamma_map",
           "MAX_GAMMA_STEP", "ROTATION_COST", "SMOOTHNESS"]
