"""Tests of the TOML search plans: loading, the built-in gait6, and every kind of refusal."""

import copy

import pytest

from fir.matrix import Triangle
from fir.plan import builtin_plans, load_plan, parse_plan

BASE = {
    "name": "t",
    "matrix": [
        {"marker": "a", "shape": "rectangle", "height": 10, "width": 20, "anchor": "fixed",
         "offset": [50, 100]},
        {"marker": "b", "shape": "triangle", "length": 20, "angle": 60, "anchor": "a",
         "offset": [5, 0]},
    ],
}


def _with(path, value):
    d = copy.deepcopy(BASE)
    node = d
    for k in path[:-1]:
        node = node[k]
    if value is KeyError:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return d


def test_parse_minimal_plan():
    """A small plan parses with the defaults (d = 10.24, spacing d/2, middle-outwards)."""
    p = parse_plan(BASE, "t.toml")
    assert p.markers == ("a", "b") and p.marker_diameter == 10.24
    assert p.matrices[1].shape == Triangle(20.0, 60.0)
    assert p.matrices[0].lattice.row_step == 5 and p.matrices[0].order == "middle"


def test_gait6_is_builtin_and_has_the_paper_shapes():
    """gait6 loads by name: rectangle, triangle, two triangles, rectangle with two markers."""
    assert "gait6" in builtin_plans()
    p = load_plan("gait6")
    assert p.markers == ("trochanter", "thigh", "shank", "malleolus", "heel", "metatarsal")
    kinds = [type(m.shape).__name__ for m in p.matrices]
    assert kinds == ["Rectangle", "Triangle", "Triangle", "Triangle", "Rectangle"]
    assert p.matrices[0].anchor == "fixed" and p.matrices[-1].markers == ("heel", "metatarsal")
    a1, a2, a3 = (p.matrices[i].shape.angle_deg for i in (1, 2, 3))
    assert a1 < a2 and a1 < a3


@pytest.mark.parametrize("path,value,key,what", [
    (("colour",), "red", "colour", "unknown key"),
    (("matrix", 0, "heigth"), 3, "matrix[0].heigth", "unknown key"),
    (("matrix", 0, "height"), "ten", "matrix[0].height", "must be a number"),
    (("matrix", 0, "height"), -4, "matrix[0].height", "greater than zero"),
    (("matrix", 0, "width"), 0, "matrix[0].width", "greater than zero"),
    (("matrix", 1, "anchor"), "zz", "matrix[1].anchor", "not a marker of an earlier matrix"),
    (("matrix", 0, "anchor"), "b", "matrix[0].anchor", "not a marker of an earlier matrix"),
    (("matrix", 1, "marker"), "a", "matrix[1].markers[0]", "duplicate marker name"),
    (("matrix", 0, "helper"), 1, "matrix[0].helper", "true or false"),
    (("matrix", 0, "offset"), [1], "matrix[0].offset", "two numbers"),
    (("matrix", 0, "length"), 5, "matrix[0].length", "not a size of a rectangle"),
    (("matrix", 0, "spacing"), 0.9, "matrix[0].spacing", "allow_sparse"),
    (("matrix", 0, "order"), "spiral", "matrix[0].order", "must be one of"),
    (("marker_diameter",), 0, "marker_diameter", "greater than zero"),
    (("matrix", 1, "angle"), KeyError, "matrix[1].angle", "missing"),
])
def test_plan_refusals(path, value, key, what):
    """Each kind of bad plan is refused as '<file>: <key path>: <what is wrong>'."""
    with pytest.raises(ValueError) as exc:
        parse_plan(_with(path, value), "bad.toml")
    msg = str(exc.value)
    assert msg.startswith(f"bad.toml: {key}: ") and what in msg


def test_duplicate_matrix_name_refused():
    """Two matrices with one name are refused."""
    d = _with(("matrix", 0, "name"), "m")
    d["matrix"][1]["name"] = "m"
    with pytest.raises(ValueError, match=r"bad.toml: matrix\[1\].name: duplicate matrix name"):
        parse_plan(d, "bad.toml")


def test_allow_sparse_accepts_with_warning(caplog):
    """allow_sparse = true accepts a spacing above d/sqrt(2) and logs a warning."""
    d = _with(("matrix", 0, "spacing"), 0.9)
    d["matrix"][0]["allow_sparse"] = True
    p = parse_plan(d, "s.toml")
    assert not p.matrices[0].lattice.guarantees() and "markers can be missed" in caplog.text


def test_load_plan_from_file_and_errors(tmp_path):
    """load_plan reads a file; a missing file or bad TOML is one ValueError naming the file."""
    f = tmp_path / "p.toml"
    f.write_text('name = "x"\n[[matrix]]\nmarker = "a"\nshape = "rectangle"\nheight = 5\n'
                 'width = 5\noffset = [10, 10]\n')
    assert load_plan(f).markers == ("a",)
    with pytest.raises(ValueError, match="cannot read"):
        load_plan(tmp_path / "none.toml")
    g = tmp_path / "g.toml"
    g.write_text("name = \n")
    with pytest.raises(ValueError, match="g.toml"):
        load_plan(g)
