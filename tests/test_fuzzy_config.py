"""Fuzzy banks read from and written to TOML."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sfc_pin.errors import RobotFileNotFoundError, SettingsError, UnknownNameError
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.fuzzy.config import bank_to_toml, load_bank_toml, toml_joint_names
from sfc_pin.fuzzy.rules import TABLE_1, JointPartition

EXAMPLE = """
[joints.shoulder]
error = [0.1222, 3.1416]        # p1, p2
error_rate = [0.7854, 3.1416]
output = [48.87, 122.17]        # y1, y2
# rules = [[-2, -2, -1, 0, 0], ...]   # optional; Table 1 when absent
"""

ELBOW = """
[joints.elbow]
error = [0.01, 1.5]
error_rate = [1.5, 3]
output = [52, 104.5]
rules = [
    [-2, -2, -1, 0, 0],
    [-2, -2, -1, 0, 1],
    [-1, -1, 0, 1, 1],
    [-1, 0, 1, 2, 2],
    [0, 0, 1, 1, 2],
]
"""


def _write(tmp_path: Path, text: str, name: str = "bank.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_example_file_loads_with_table_1(tmp_path: Path) -> None:
    """The documented example loads; without 'rules' the joint uses Table 1."""
    bank = load_bank_toml(_write(tmp_path, EXAMPLE + ELBOW), ["shoulder", "elbow"])
    shoulder, elbow = bank.partitions
    assert bank.names == ("shoulder", "elbow")
    assert shoulder == JointPartition((0.1222, 3.1416), (0.7854, 3.1416), (48.87, 122.17),
                                      TABLE_1, "shoulder")
    assert elbow.error_rate == (1.5, 3.0) and elbow.output == (52.0, 104.5)
    assert elbow.rules[4] == (0, 0, 1, 1, 2)


def test_joints_follow_the_robot_order(tmp_path: Path) -> None:
    """The bank takes the order of joint_names, not the file's; toml_joint_names gives the
    file's order."""
    path = _write(tmp_path, EXAMPLE + ELBOW)
    assert toml_joint_names(path) == ["shoulder", "elbow"]
    assert load_bank_toml(path, ["elbow", "shoulder"]).names == ("elbow", "shoulder")


def test_round_trip_is_exact(tmp_path: Path) -> None:
    """bank_to_toml then load_bank_toml gives back the same partitions, to the last bit,
    including custom tables, odd shapes and names that need quoting."""
    rules = ((-3, -2, -1, -1, 0, 1, 1), (-2, -1, -1, 0, 1, 1, 2), (-1, -1, 0, 1, 1, 2, 3))
    bank = SectorialFuzzyBank([
        *SectorialFuzzyBank.paper().partitions,
        JointPartition((1e-5,), (0.1, 0.2, 1 / 3), (1.0, 2.5, 7e10), rules, "wrist 1.b"),
    ])
    text = bank_to_toml(bank)
    loaded = load_bank_toml(_write(tmp_path, text), list(bank.names))
    assert loaded.partitions == bank.partitions
    assert bank_to_toml(loaded) == text
    assert '[joints."wrist 1.b"]' in text and "[joints.shoulder]" in text


def test_defaults_fill_absent_joints(tmp_path: Path) -> None:
    """A joint absent from the file takes its default, under its own name."""
    default = JointPartition((0.2, 1.0), (0.5, 2.0), (3.0, 9.0), name="anything")
    bank = load_bank_toml(_write(tmp_path, EXAMPLE), ["shoulder", "elbow"],
                          defaults={"elbow": default})
    assert bank.names == ("shoulder", "elbow")
    assert bank.partitions[1].error == (0.2, 1.0) and bank.partitions[1].name == "elbow"


def test_missing_joint_without_default(tmp_path: Path) -> None:
    """A joint with neither a table nor a default is an error listing every such joint."""
    with pytest.raises(SettingsError, match=r"no partition for joint\(s\) elbow, wrist and no "
                                          r"default"):
        load_bank_toml(_write(tmp_path, EXAMPLE), ["shoulder", "elbow", "wrist"])


def test_unknown_joint(tmp_path: Path) -> None:
    """A joint the robot does not have is refused, listing the valid names."""
    with pytest.raises(UnknownNameError,
                       match=r"joint 'elbow' not found \(in .*bank.toml\); joints are: "
                             r"shoulder, wrist"):
        load_bank_toml(_write(tmp_path, EXAMPLE + ELBOW), ["shoulder", "wrist"])


def test_missing_file(tmp_path: Path) -> None:
    """A missing file raises RobotFileNotFoundError naming the configuration file."""
    path = tmp_path / "absent.toml"
    with pytest.raises(RobotFileNotFoundError, match=r"configuration file not found: .*absent"):
        load_bank_toml(path, ["shoulder"])
    with pytest.raises(FileNotFoundError):
        toml_joint_names(path)


#: The cases of test_bad_files whose values make no valid partition (the joint's error).
_PARTITION_CASES = frozenset({"p1>=p2", "zero-rate", "negative-output", "even-table",
                              "level-beyond-outputs", "float-level", "flat-rules"})


@pytest.mark.parametrize(
    ("text", "error", "match"),
    [
        ("[joints.shoulder\nerror = [1, 2]\n", SettingsError, r"bank.toml: invalid TOML: "),
        ("[joints.shoulder]\nerror = [1, 2]\nerror_rate = [1, 2]\noutput = [1, 2]\ngain = 3\n",
         SettingsError, r"joint 'shoulder': unknown key\(s\) 'gain'; valid keys are: error, "
                      r"error_rate, output, rules"),
        ("[joints.shoulder]\nerror = [1, 2]\noutput = [1, 2]\n", SettingsError,
         r"joint 'shoulder': missing field\(s\) 'error_rate'; required are"),
        ("[joints.shoulder]\nerror = [1, 'x']\nerror_rate = [1, 2]\noutput = [1, 2]\n",
         SettingsError, r"joint 'shoulder': field 'error' must be a list of numbers, received "
                      r"\[1, 'x'\]"),
        ("[joints.shoulder]\nerror = [1, 2]\nerror_rate = 3\noutput = [1, 2]\n", SettingsError,
         r"field 'error_rate' must be a non-empty list of numbers, received 3"),
        ("[joints.shoulder]\nerror = [1, 2]\nerror_rate = [1, 2]\noutput = [true, 2]\n",
         SettingsError, r"field 'output' must be a list of numbers"),
        ("gains = 3\n[joints.shoulder]\nerror = [1, 2]\n", SettingsError,
         r"unknown top-level key\(s\) 'gains'; expected only 'joints'"),
        ("joints = 3\n", SettingsError, r"'joints' must be a table"),
        ("[joints]\nshoulder = 3\n", SettingsError, r"joint 'shoulder' must be a table"),
        ("[joints.shoulder]\nerror = [2, 1]\nerror_rate = [1, 2]\noutput = [1, 2]\n",
         SettingsError, r"^joint 'shoulder': field 'error': expected 0 < p1 < p2 .* received "
                         r"\(2\.0, 1\.0\) \(in .*bank.toml\)$"),
        ("[joints.shoulder]\nerror = [1, 2]\nerror_rate = [0, 2]\noutput = [1, 2]\n",
         SettingsError, r"joint 'shoulder': field 'error_rate': .*positive"),
        ("[joints.shoulder]\nerror = [1, 2]\nerror_rate = [1, 2]\noutput = [-1, 2]\n",
         SettingsError, r"joint 'shoulder': field 'output': expected 0 < y1 < y2"),
        ("[joints.shoulder]\nerror = [1, 2]\nerror_rate = [1, 2]\noutput = [1, 2]\n"
         "rules = [[0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]]\n",
         SettingsError, r"joint 'shoulder': field 'rules': expected an odd number of rows"),
        ("[joints.shoulder]\nerror = [1, 2]\nerror_rate = [1, 2]\noutput = [1, 2]\n"
         "rules = [[0, 0, 3, 0, 0], [0, 0, 0, 0, 0], [0, 0, 0, 0, 0], [0, 0, 0, 0, 0], "
         "[0, 0, 0, 0, 0]]\n",
         SettingsError, r"joint 'shoulder': field 'rules': row 0, column 2: expected a level "
                         r"in \[-2, 2\]"),
        ("[joints.shoulder]\nerror = [1, 2]\nerror_rate = [1, 2]\noutput = [1, 2]\n"
         "rules = [[0, 0, 1.5, 0, 0]]\n",
         SettingsError, r"joint 'shoulder': field 'rules': expected integer levels, received "
                         r"1\.5"),
        ("[joints.shoulder]\nerror = [1, 2]\nerror_rate = [1, 2]\noutput = [1, 2]\n"
         "rules = [1, 2]\n",
         SettingsError, r"joint 'shoulder': field 'rules': expected a list of rows"),
    ],
    ids=["syntax", "unknown-key", "missing-field", "non-number", "not-a-list", "bool",
         "top-level-key", "joints-not-table", "joint-not-table", "p1>=p2", "zero-rate",
         "negative-output", "even-table", "level-beyond-outputs", "float-level", "flat-rules"],
)
def test_bad_files(request: pytest.FixtureRequest, tmp_path: Path, text: str, error: type,
                   match: str) -> None:
    """Each kind of bad file gives its own one-line error naming the joint and the field;
    an error of a partition's values carries its joint (``joint``, the message's prefix)."""
    with pytest.raises(error, match=match) as info:
        load_bank_toml(_write(tmp_path, text), ["shoulder"])
    assert "\n" not in str(info.value)
    partition = request.node.callspec.id in _PARTITION_CASES
    assert getattr(info.value, "joint", None) == ("shoulder" if partition else None)
    assert str(info.value).startswith("joint 'shoulder': ") == partition


def test_loaded_bank_evaluates(tmp_path: Path) -> None:
    """A loaded bank is a working bank (its output at a node is the table singleton)."""
    bank = load_bank_toml(_write(tmp_path, EXAMPLE), ["shoulder"])
    np.testing.assert_allclose(bank([0.1222], [0.0]), [48.87])


@pytest.mark.parametrize("value", ["1e300", "1e308", "nan", "inf", "-inf", "10000000000000"])
def test_huge_or_non_finite_numbers_refused(tmp_path, value):
    """Breakpoints or singletons beyond MAX_MAGNITUDE (or NaN, inf) are refused with the
    joint and field, before any check could overflow."""
    path = tmp_path / "bank.toml"
    path.write_text(EXAMPLE.replace("[48.87, 122.17]", f"[48.87, {value}]"))
    with pytest.raises(SettingsError, match=r"joint 'shoulder': field 'output': .* magnitude"):
        load_bank_toml(path, ["shoulder"])


def test_too_many_joints_refused_before_building(tmp_path):
    """A file with more than MAX_JOINTS joint tables is refused when read, by its count."""
    from sfc_pin.fuzzy.config import MAX_JOINTS

    path = tmp_path / "many.toml"
    path.write_text("".join(f"[joints.j{i}]\nerror = [1, 2]\nerror_rate = [1, 2]\n"
                            f"output = [1, 2]\n" for i in range(MAX_JOINTS + 1)))
    with pytest.raises(SettingsError, match=rf"{MAX_JOINTS + 1:,} joints; .* at most"):
        toml_joint_names(path)


def test_large_file_refused_unread(tmp_path):
    """A file above MAX_TOML_BYTES is refused by its size (a comment padding it out)."""
    from sfc_pin.fuzzy.config import MAX_TOML_BYTES

    path = tmp_path / "big.toml"
    path.write_text(EXAMPLE + "#" * MAX_TOML_BYTES + "\n")
    with pytest.raises(SettingsError, match="larger than"):
        load_bank_toml(path, ["shoulder"])


def test_deeply_nested_toml_refused(tmp_path):
    """Arrays nested thousands deep are an invalid-TOML SettingsError, not a RecursionError."""
    path = tmp_path / "deep.toml"
    path.write_text("x = " + "[" * 5000 + "]" * 5000 + "\n")
    with pytest.raises(SettingsError, match="invalid TOML"):
        toml_joint_names(path)


def test_long_fields_refused(tmp_path):
    """A field with more than MAX_FIELD_LENGTH numbers is refused, naming it."""
    from sfc_pin.fuzzy.config import MAX_FIELD_LENGTH

    path = tmp_path / "long.toml"
    numbers = ", ".join(str(i + 1) for i in range(MAX_FIELD_LENGTH + 1))
    path.write_text(EXAMPLE.replace("[0.1222, 3.1416]", f"[{numbers}]"))
    with pytest.raises(SettingsError, match=rf"field 'error' has {MAX_FIELD_LENGTH + 1} numbers"):
        load_bank_toml(path, ["shoulder"])
