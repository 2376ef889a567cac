"""The one .parm reader and writer (onboard/field/parm_file.py)."""
import pytest

from onboard.field.parm_file import (ParmFileError, as_float32, format_parm, format_value,
                                     parse_parm_text, read_parm_file)


def test_both_separators_comments_and_order():
    lines = parse_parm_text("# head\nCRUISE_SPEED 1.5\n\nWP_SPEED,2.25  # note\nFS_ACTION\t2\n", "a.parm")
    assert [(p.name, p.value, p.lineno) for p in lines] == [
        ("CRUISE_SPEED", 1.5, 2), ("WP_SPEED", 2.25, 4), ("FS_ACTION", 2.0, 5)]


@pytest.mark.parametrize("text, message", [
    ("JUSTANAME\n", r"a.parm:1: expected 'NAME VALUE', got 'JUSTANAME'"),
    ("A 1 2\n", r"a.parm:1: expected 'NAME VALUE'"),
    ("cruise_speed 1\n", r"a.parm:1: 'cruise_speed' is not a parameter name"),
    ("ABCDEFGHIJKLMNOPQ 1\n", r"at most 16 characters"),
    ("WP_SPEED fast\n", r"a.parm:1: value of WP_SPEED must be a number, got 'fast'"),
    ("WP_SPEED nan\n", r"a.parm:1: value of WP_SPEED must be finite"),
    ("SYSID_THISMAV {boat_id}\n", r"a.parm:1: SYSID_THISMAV is the template placeholder \{boat_id\}: "
                                  r"write the boat's file with `scarab params render"),
    ("WP_SPEED 1\n\nWP_SPEED 2\n", r"a.parm:3: WP_SPEED is already set on line 1"),
])
def test_errors_name_file_line_and_problem(text, message):
    with pytest.raises(ParmFileError, match=message):
        parse_parm_text(text, "a.parm")


def test_unreadable_file(tmp_path):
    with pytest.raises(ParmFileError, match="missing.parm: cannot read parameter file"):
        read_parm_file(tmp_path / "missing.parm")
    binary = tmp_path / "b.parm"
    binary.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(ParmFileError, match="b.parm: not a text file"):
        read_parm_file(binary)


@pytest.mark.parametrize("value, text", [(0.3, "0.3"), (1.5, "1.5"), (921, "921"), (-1, "-1"),
                                          (13.2, "13.2"), (0.05, "0.05"), (1e-7, "1e-07")])
def test_values_are_written_as_the_shortest_float32_text(value, text):
    assert format_value(as_float32(value)) == text
    assert as_float32(float(text)) == as_float32(value)


def test_written_file_reads_back(tmp_path):
    values = {"WP_SPEED": as_float32(2.1), "FS_ACTION": 2.0, "ATC_STR_RAT_FF": as_float32(0.6)}
    f = tmp_path / "saved.parm"
    f.write_text(format_parm(values, ["saved from system 3"]))
    assert f.read_text().splitlines()[:2] == ["# saved from system 3", "ATC_STR_RAT_FF,0.6"]
    assert {p.name: as_float32(p.value) for p in read_parm_file(f)} == values
