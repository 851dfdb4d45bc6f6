"""Small CLS toolpaths the tests convert: an approach, a plunge and a few cuts over the sample part."""

from __future__ import annotations

#: The approach and the plunge every short part starts with (x, y, z mm, tool axis +z).
_START = ("RAPID", "GOTO/-80.0000,-60.0000,26.0000,0,0,1", "FEDRAT/MMPM,1500.0000",
          "GOTO/-80.0000,-60.0000,1.0000,0,0,1", "GOTO/-70.0000,-60.0000,1.0000,0,0,1")


def short_cls(name: str, *more: str) -> str:
    """A CLS toolpath named ``name``: :data:`_START`, then a GOTO to each ``"x,y,z"`` of ``more`` [mm]."""
    lines = [f"TOOL PATH/{name},TOOL,BALL_D10", *_START, *(f"GOTO/{xyz},0,0,1" for xyz in more), "END-OF-PATH"]
    return "\n".join(lines) + "\n"


def pass_cls(name: str, y: int) -> str:
    """:func:`short_cls` ending on a cut to y = -``y`` mm: parts that differ by ``y`` only."""
    return short_cls(name, f"-60.0000,-{y}.0000,1.5000")


#: A CLS toolpath whose line :data:`SYNTAX_ERROR_LINE` is a GOTO with two coordinates.
SYNTAX_ERROR_CLS = """TOOL PATH/BAD,TOOL,BALL_D10
RAPID
GOTO/-80.0000,-60.0000,26.0000,0,0,1
GOTO/-70.0000,-60.0000
END-OF-PATH
"""
SYNTAX_ERROR_LINE = 4


def cam_folder(root, files: dict[str, str]):
    """A folder ``root`` (a Path) holding ``files`` (relative path -> text), its sub-folders made; ``root``."""
    for name, text in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text)
    return root


def random_joint_motion(profile, n: int, seed: int, rapid_share: float):
    """n joint configurations [rad] inside 80 % of ``profile``'s limits and the kind of each point:
    joint moves (rapids) at random with probability ``rapid_share``, the first point a rapid."""
    import numpy as np

    from robopp.toolpath import MotionKind

    rng = np.random.default_rng(seed)
    q = rng.uniform(0.8 * profile.q_min, 0.8 * profile.q_max, (n, 6))
    kind = np.where(rng.random(n) < rapid_share, MotionKind.RAPID, MotionKind.FEED).astype(np.int8)
    kind[0] = MotionKind.RAPID
    return q, kind
