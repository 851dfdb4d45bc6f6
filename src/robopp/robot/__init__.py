"""Robot profiles and kinematics.

- :mod:`robopp.robot.profile`: :class:`Profile`, :func:`load_profile` (TOML schema in its docstring)
- :mod:`robopp.robot.kinematics`: OPW forward / inverse kinematics, Jacobian, branches, singularities
  (dispatching to :mod:`robopp.robot.chain` for arms that are not OPW)
- :mod:`robopp.robot.chain`: :class:`ChainKinematics`, numerical IK on a six-joint chain
- :mod:`robopp.robot.opw_fit`: OPW parameters fitted to a chain, and how far it is from OPW
- :mod:`robopp.robot.urdf`, :mod:`robopp.robot.from_urdf`: a profile from a URDF (``robopp robots add``)
- :mod:`robopp.robot.conventions`: controller joint values and Yaskawa pulses
- :mod:`robopp.robot.transforms`: X,Y,Z,W,P,R poses and fixed-axis XYZ angles
- :mod:`robopp.robot.pinocchio_model`: an independent pinocchio model for checks
"""

from robopp._lazy import lazy_names

#: Where each name of ``robopp.robot`` lives; its module is imported on first use (PEP 562), so
#: that loading a profile (:mod:`robopp.robot.profile`) does not import the chain IK and its
#: OPW fit for an OPW robot.
_HOMES = {
    **dict.fromkeys(("Profile", "load_profile", "list_profiles", "profile_to_dict", "profile_to_toml", "with_stiffness",
                     "with_cell"), "profile"),
    **dict.fromkeys(("OPWParameters", "fk", "ik", "jacobian", "branch_of", "within_limits", "wrap_to_reference",
                     "near_wrist_singularity", "near_elbow_singularity"), "kinematics"),
    "ChainKinematics": "chain",
    **dict.fromkeys(("controller_from_joints", "joints_from_controller", "pulses_from_joints", "joints_from_pulses"),
                    "conventions"),
}

__all__ = [*_HOMES]

__getattr__, __dir__ = lazy_names(__name__, _HOMES)
