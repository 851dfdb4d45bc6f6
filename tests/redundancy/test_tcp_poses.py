"""TcpPoses (issue 17): a plan's TCP poses made a block of rows at a time when indexed are, bit for bit,
those of the whole stack made at once, for every way an array is indexed, with and without given rows
(via points)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from robopp.program import RobotProgram
from robopp.redundancy.problem import TcpPoses, tcp_rotation, tcp_z_axes


def _stack(n: int, seed: int, n_given: int):
    rng = np.random.default_rng(seed)
    axis = rng.normal(size=(n, 3))
    axis[np.linalg.norm(axis, axis=1) < 1e-3] = (0.0, 0.0, 1.0)
    gamma = rng.uniform(-40.0, 40.0, n)                       # continuous γ: whole turns and more
    p = rng.uniform(-2.0, 2.0, (n, 3))
    rows = np.sort(rng.choice(n, min(n_given, n), replace=False))
    poses = rng.normal(size=(len(rows), 4, 4))
    whole = np.zeros((n, 4, 4))                               # the stack made at once, as the plan made it
    whole[:, :3, :3] = tcp_rotation(tcp_z_axes(axis), gamma)
    whole[:, :3, 3], whole[:, 3, 3] = p, 1.0
    whole[rows] = poses
    return TcpPoses(p, axis, gamma, rows, poses), whole


@st.composite
def _keys(draw, n: int):
    """A key of every kind an emitter or a test indexes poses with, with or without trailing indices."""
    kind = draw(st.sampled_from(["slice", "int", "array", "mask", "ellipsis"]))
    if kind == "slice":
        rows = slice(draw(st.integers(-n - 2, n + 2)), draw(st.integers(-n - 2, n + 2)),
                     draw(st.sampled_from([None, 1, 2, 3, -1, -2])))
    elif kind == "int":
        rows = draw(st.integers(-n, n - 1))
    elif kind == "array":
        rows = np.array(draw(st.lists(st.integers(-n, n - 1), max_size=2 * n)), dtype=int)
    elif kind == "mask":
        rows = np.array(draw(st.lists(st.booleans(), min_size=n, max_size=n)), dtype=bool)
    else:
        return draw(st.sampled_from([(Ellipsis, slice(None, 3), 3), (Ellipsis, 2), Ellipsis]))
    rest = draw(st.sampled_from([(), (slice(None, 3), 3), (slice(None, 3), slice(None, 3)), (3,), (0, 2)]))
    return (rows, *rest) if rest else rows


@settings(max_examples=300, deadline=None)
@given(data=st.data(), n=st.integers(1, 40), seed=st.integers(0, 2**32 - 1), n_given=st.integers(0, 6))
def test_indexed_poses_are_those_of_the_whole_stack(data, n, seed, n_given):
    poses, whole = _stack(n, seed, n_given)
    key = data.draw(_keys(n))
    got, expected = poses[key], whole[key]
    assert got.shape == expected.shape
    assert got.tobytes() == np.ascontiguousarray(expected).tobytes()


def test_the_stack_reads_as_the_array_it_stands_for():
    poses, whole = _stack(50, 7, 4)
    assert len(poses) == 50 and poses.shape == (50, 4, 4) and poses.ndim == 3
    assert np.asarray(poses).tobytes() == whole.tobytes()
    assert (np.eye(4) @ poses).tobytes() == (np.eye(4) @ whole).tobytes()
    program = RobotProgram("P", np.zeros((50, 6)), poses, np.zeros(50, np.int8), np.ones(50), np.zeros(50, int))
    assert program.T_user_tcp is poses


def test_blocks_of_any_size_are_the_rows_of_the_whole_stack():
    poses, whole = _stack(3000, 11, 9)
    for size in (1, 2, 7, 97, 1332, 2999):
        blocks = np.concatenate([poses[start:start + size] for start in range(0, 3000, size)])
        assert blocks.tobytes() == whole.tobytes(), f"blocks of {size}"
