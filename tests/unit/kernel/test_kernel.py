import numpy as np
import pytest
from numba import njit

from voabench.kernel import Field, Packed, view1, view2, view3
from voabench.kernel.tick import Param, TickDims, TickF, TickI, TickState


class Demo(Field):
    VEC = "n"
    MAT = ("n", 3)
    CUBE = (2, "n", 4)
    SCALARS = 5


@njit(cache=False)
def _write_through_views(buf: np.ndarray, lay: np.ndarray) -> None:
    view1(buf, lay, TickF.THETA)[:] = 1.0
    view2(buf, lay, TickF.A)[1, 2] = 2.0
    view3(buf, lay, TickF.JACOBIANS)[1, 0, 3] = 3.0
    view1(buf, lay, TickF.PARAMS)[Param.D2] = 4.0


def test_indices_follow_declaration_order_and_fields_tile_the_buffer():
    assert [int(f) for f in Demo] == [0, 1, 2, 3]
    packed = Packed(Demo, {"n": 2}, np.float64)
    sizes = [2, 6, 16, 5]
    np.testing.assert_array_equal(packed.lay[:, 0], np.cumsum([0, *sizes[:-1]]))
    assert packed.buf.size == sum(sizes)
    assert packed[Demo.CUBE].shape == (2, 2, 4)
    assert packed[Demo.SCALARS].shape == (5,)
    for f in Demo:
        assert np.shares_memory(packed[f], packed.buf)


def test_compiled_views_are_the_python_views():
    # compiled views are exercised on the package's own field lists only: a cached kernel
    # records the field list of each call, which must be importable wherever the cache is read
    st = TickState(TickDims(n_arm=6, n_obstacles=1, n_links=6, per_pair=1))
    _write_through_views(st.f.buf, st.f.lay)
    np.testing.assert_array_equal(st.f[TickF.THETA], np.ones(6))
    assert st.f[TickF.A][1, 2] == 2.0
    assert st.f[TickF.JACOBIANS][1, 0, 3] == 3.0
    assert st.params[Param.D2] == 4.0
    assert np.count_nonzero(st.f.buf) == 9


def test_missing_dimension_and_foreign_field_are_errors():
    with pytest.raises(ValueError, match="'n'"):
        Packed(Demo, {}, np.float64)
    packed = Packed(Demo, {"n": 1}, np.float64)
    with pytest.raises(TypeError, match="not a field of Demo"):
        packed[TickF.THETA]


def test_too_many_dimensions_is_an_error():
    with pytest.raises(ValueError, match="dimensions"):

        class Bad(Field):
            X = (1, 2, 3, 4)


def test_tick_state_sizes():
    st = TickState(TickDims(n_arm=6, n_obstacles=2, n_links=5, per_pair=3))
    f, i = st.f, st.i
    assert f[TickF.JACOBIANS].shape == (7, 3, 8)
    assert f[TickF.G].shape == (30, 8) and f[TickF.H].shape == (30,)
    assert f[TickF.LATCHED].shape == (10, 3)
    assert f[TickF.PARAMS].shape == (len(Param),)
    assert i[TickI.ACTIVE].shape == (10,) and i[TickI.LINKS].shape == (5,)
    assert st.args[0] is f.buf and st.args[3] is i.lay
    assert st.f.buf.size == sum(int(np.prod(f[x].shape)) for x in TickF)


def test_record_layout_tiles_the_row_and_names_the_float_columns():
    from voabench.kernel.record import RecordF, RecordLayout

    n_arm, n, n_pairs = 6, 8, 5
    # without link-link pairs the table has no min_self_distance_m column (the row keeps it)
    plain = RecordLayout(n_arm, n, n_pairs)
    assert "min_self_distance_m" not in [name for name, _ in plain.float_columns()]
    layout = RecordLayout(n_arm, n, n_pairs, n_self=1)
    # t, theta, pose, r, r_d, 4 distances / errors, theta_dot, 4 QP checks, 9 counters, pairs
    assert layout.width == plain.width == 1 + n_arm + 3 + 3 + 3 + 4 + n + 4 + 9 + n_pairs
    assert layout.span(RecordF.DISTANCE) == slice(layout.width - n_pairs, layout.width)
    assert layout.offset(RecordF.TICK_NS) == layout.width - n_pairs - 1
    cols = layout.float_columns()
    names = [name for name, _ in cols]
    # the float columns fill the row up to the counters, in order, each named once
    assert [c for _, c in cols] == list(range(layout.offset(RecordF.ACTIVE_ROWS)))
    assert len(set(names)) == len(names)
    assert names[: 1 + n_arm] == ["t", *[f"theta_{i}" for i in range(1, n_arm + 1)]]
    start = names.index("theta_dot_1")
    assert names[start : start + n] == [f"theta_dot_{i}" for i in range(1, n + 1)]
    assert names[-1] == "objective"
