import numpy as np
import pytest

from lcom.model.grid import FREE, FURNITURE, WALL, Direction, GridMap, MapError, Pose

MAP = """
#####
#..=#
#.#.#
#####
"""


def test_text_format_has_north_at_the_top():
    g = GridMap.from_text(MAP)
    assert (g.width, g.height) == (5, 4)
    # first text line is the highest row y = 3
    assert (g.cells[3] == WALL).all()
    assert g.cells[2, 3] == FURNITURE  # '=' in the second text line, column 3
    assert g.cells[1, 2] == WALL and g.cells[1, 1] == FREE
    assert g.to_text() == MAP.strip()


def test_candidates_are_free_and_furniture_cells():
    g = GridMap.from_text(MAP)
    cand = set(g.candidate_cells())
    assert cand == {(1, 2), (2, 2), (3, 2), (1, 1), (3, 1)}


def test_move_turns_then_steps_only_into_free_cells():
    g = GridMap.from_text(MAP)
    p = Pose(1, 1, Direction.E)
    assert g.move(p, Direction.N) == Pose(1, 2, Direction.N)
    assert g.move(p, Direction.E) == Pose(1, 1, Direction.E)  # (2,1) is a wall: only turn
    assert g.move(Pose(2, 2, 0), Direction.E) == Pose(2, 2, Direction.E)  # furniture blocks


@pytest.mark.parametrize(
    "text,msg",
    [("###\n###", "no free cell"), ("#.x\n...", "unknown map character 'x'"), ("..\n...", "every row needs the same width")],
)
def test_bad_maps_get_clear_errors(text, msg):
    with pytest.raises(MapError, match=msg):
        GridMap.from_text(text)


def test_start_pose_on_a_wall_is_refused():
    g = GridMap.from_text(MAP)
    with pytest.raises(MapError, match="stands on a wall"):
        g.check_pose(Pose(0, 0, 0))
    with pytest.raises(MapError, match="furniture"):
        g.check_pose(Pose(3, 2, 0))
    with pytest.raises(MapError, match="outside"):
        g.check_pose(Pose(9, 9, 0))


def test_world_cell_round_trip():
    g = GridMap(np.zeros((4, 6), dtype=np.int8), resolution=0.25)
    for x, y in [(0, 0), (5, 3), (2, 1)]:
        assert g.world_to_cell(*g.cell_center(x, y)) == (x, y)


def test_map_errors_name_the_file_and_a_one_based_row(tmp_path):
    import pytest

    from lcom.model.grid import GridMap, MapError

    bad = tmp_path / "room.txt"
    bad.write_text("#####\n#..x#\n#####\n")
    with pytest.raises(MapError, match=r"room.txt.*'x' in row 2 \(1-based.*column 4"):
        GridMap.from_file(str(bad))
    bad.write_text("#####\n#...#\n####\n")
    with pytest.raises(MapError, match=r"room.txt.*row 3 \(1-based.*has 4 cells where row 1 has 5"):
        GridMap.from_file(str(bad))
    with pytest.raises(MapError, match="cannot read map file"):
        GridMap.from_file(str(tmp_path / "missing.txt"))


def test_a_map_with_one_free_cell_is_a_clear_error(tmp_path):
    import pytest

    from lcom.model.grid import MapError
    from lcom_plugins.environments.grid import GridEnvironment

    one = tmp_path / "one.txt"
    one.write_text("###\n#.#\n###\n")
    with pytest.raises(MapError, match="1 cell.*can hold an object"):
        GridEnvironment(maps=[str(one)]).tasks(1, 0)


# ---------------------------------------------------------------- mutation testing
def test_array_maps_are_checked_copied_and_read_only():
    with pytest.raises(MapError, match="non-empty 2-D array of cells, got shape \\(5,\\)"):
        GridMap(np.zeros(5, dtype=np.int8))
    with pytest.raises(MapError, match="non-empty 2-D"):
        GridMap(np.zeros((0, 3), dtype=np.int8))
    assert GridMap(np.zeros((1, 1), dtype=np.int8)).n_cells == 1  # one free cell is a map
    with pytest.raises(MapError, match=r"cell \(1, 0\) has value [^;]*\b5\b"):
        GridMap(np.array([[0, 5], [7, 0]]))  # the first bad cell in row-major order
    with pytest.raises(MapError, match="resolution must be positive metres per cell, got 0"):
        GridMap(np.zeros((2, 2), dtype=np.int8), resolution=0)
    mine = np.zeros((2, 3), dtype=np.int8)
    g = GridMap(mine)
    mine[0, 0] = WALL  # the caller's array stays theirs (writable) and the map keeps its own copy
    assert g.cells[0, 0] == 0 and g.cells.dtype == np.int8
    with pytest.raises(ValueError):
        g.cells[0, 0] = WALL


def test_resolution_is_kept_by_from_text_and_from_file(tmp_path):
    assert GridMap.from_text("..", 0.5).resolution == 0.5
    p = tmp_path / "m.txt"
    p.write_text("#..\n#..\n", encoding="utf-8")
    assert GridMap.from_file(str(p)).resolution == 0.25
    assert GridMap.from_file(str(p), 0.6).resolution == 0.6
    assert GridMap.from_file(str(p)).cells.dtype == np.int8
    with pytest.raises(MapError, match="empty map text"):
        GridMap.from_text("\n  \n")


def test_bounds_at_each_edge():
    g = GridMap.from_text("...\n...")  # 3 wide, 2 high
    assert g.in_bounds(2, 1) and not g.in_bounds(3, 0) and not g.in_bounds(0, 2)
    assert not g.in_bounds(-1, 0) and not g.in_bounds(0, -1) and not g.in_bounds(3, 2)


def test_every_heading_is_a_valid_pose_and_no_other():
    g = GridMap.from_text("...\n...")
    for t in range(4):
        assert g.check_pose(Pose(1, 1, t)) == Pose(1, 1, t)
    with pytest.raises(MapError, match="heading 4 is not one of N=0, E=1, S=2, W=3"):
        g.check_pose(Pose(1, 1, 4))


def test_free_poses_are_every_heading_of_every_free_cell():
    g = GridMap.from_text("#.=\n..#")  # free: (0, 0), (1, 0), (1, 1)
    assert list(g.free_poses()) == [Pose(x, y, t) for (x, y) in [(0, 0), (1, 0), (1, 1)] for t in range(4)]


def test_equality_and_hash_by_cells_and_resolution():
    a, b = GridMap.from_text("..\n.#"), GridMap.from_text("..\n.#")
    assert a == b and hash(a) == hash(b) and a is not b
    assert a != GridMap.from_text("..\n.#", 0.5) and a != GridMap.from_text("..\n..")
    assert a != "..\n.#" and a != a.cells
    assert len({a, b, GridMap.from_text("..\n..")}) == 2
