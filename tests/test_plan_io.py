"""Plan .npz files: round trips, one clear error per malformed file, fuzzing."""

import json
import math
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from doffsim.demo.subjects import subject_from_name
from doffsim.errors import DoffsimError, InvalidValueError
from doffsim.execute.safety import ISO_TS_15066_LIMITS, REGIONS, SafetyReport
from doffsim.human.names import JOINTS
from doffsim.human.tables import joint_limits
from doffsim.plan.io import SCHEMA, SCHEMA_VERSION, UNITS, load_plan, plan_header, save_plan
from doffsim.plan.plan import ROBOT_JOINT_LIMITS, ROBOT_JOINTS, Plan
from doffsim.plan.scores import ExecutionChecks, Scores
from doffsim.scene.grasp import GraspEvent
from doffsim.stance import Stance
from doffsim.validation import FrozenMap

N = 5
ARRAYS = ("times", "human_qpos", "robot_qpos", "history")
TYPED = ("scores", "safety", "checks")
#: A safety report as the monitor makes one (the face over its limit: unsafe).
SAFETY = SafetyReport(
    min_clearance=FrozenMap({r: 0.05 for r in REGIONS}),
    peak_force=FrozenMap({r: 80.0 if r == "face" else 12.5 for r in REGIONS}),
    limits=ISO_TS_15066_LIMITS, max_tool_speed_near_head=0.1, unsafe_regions=("face",))


def _fields(**changes):
    """Keyword arguments of a valid plan, with some changed."""
    rng = np.random.default_rng(3)
    fields = dict(
        task="goggles",
        variant="transfer",
        subject=subject_from_name("p50-male", seed=4),
        stance=Stance(1.0, 0.1, math.pi),
        tools={"left": "gripper", "right": "suction"},
        segment=1,
        times=np.linspace(0.0, 2.0, N),
        # Random joint values within the human's and Baxter's ranges.
        human_qpos=rng.uniform(*np.array([joint_limits()[j] for j in JOINTS]).T,
                               size=(N, len(JOINTS))),
        robot_qpos=rng.uniform(*np.array([ROBOT_JOINT_LIMITS[j] for j in ROBOT_JOINTS]).T,
                               size=(N, len(ROBOT_JOINTS))),
        events=(
            GraspEvent(0.5, "robot/right", "frame_front", "goggles", "grasp"),
            GraspEvent(1.5, "robot/right", "frame_front", "goggles", "release"),
        ),
        costs={"effort": 1.25, "legibility": 0.1 + 0.2, "total": 3.5},
        scores=Scores(hands_to_face=0.7, effort_reba=4.0, effort_rula=3.0, duration=2.0,
                      manipulability=0.02, score=54.7),
        feasible=False,
        safety=SAFETY,
        checks=ExecutionChecks(off_body=True, robot_penetration=1e-4, grasp_failures=1,
                               closure_position=0.002, closure_rotation=0.01),
        history=np.array([9.0, 5.0, 3.5]),
    )
    fields.update(changes)
    return fields


def _plan(**changes):
    return Plan(**_fields(**changes))


def _assert_same(loaded, plan):
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(loaded, name), getattr(plan, name))
        assert getattr(loaded, name).dtype == np.float64
        assert not getattr(loaded, name).flags.writeable
    for name in ("task", "variant", "subject", "stance", "segment", "events", "feasible",
                 "opened_ties"):
        assert getattr(loaded, name) == getattr(plan, name), name
    for name in ("tools", "costs"):
        assert dict(getattr(loaded, name)) == dict(getattr(plan, name)), name
    for name in TYPED:
        assert getattr(loaded, name) == getattr(plan, name), name
    assert isinstance(loaded.stance, Stance)
    assert all(isinstance(e, GraspEvent) for e in loaded.events)


@pytest.fixture(scope="module")
def valid_file():
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "plan.npz"
        save_plan(_plan(), path)
        yield path


def _entries(path):
    with np.load(path, allow_pickle=False) as npz:
        return {name: npz[name] for name in npz.files}


def _header(entries):
    return json.loads(entries["header.json"].tobytes().decode("utf-8"))


def _write(path, entries):
    with open(path, "wb") as f:
        np.savez_compressed(f, **entries)
    return path


#: Stands for the JSON text 1e400, a number that parses as infinity.
HUGE = "<1e400>"


def _edit(entries, header=None, **arrays):
    out = dict(entries)
    if header is not None:
        text = json.dumps(header).replace(json.dumps(HUGE), "1e400")
        out["header.json"] = np.frombuffer(text.encode("utf-8"), dtype=np.uint8)
    for name, value in arrays.items():
        if value is None:
            out.pop(name)
        else:
            out[name] = value
    return out


# Round trips ----------------------------------------------------------------------
def test_round_trip(tmp_path):
    plan = _plan()
    path = save_plan(plan, tmp_path / "plan.npz")
    assert path == tmp_path / "plan.npz"
    _assert_same(load_plan(path), plan)
    header = _header(_entries(path))
    assert header["schema"] == SCHEMA and header["schema_version"] == SCHEMA_VERSION
    assert header["units"] == UNITS and header["doffsim_version"]
    assert header["joint_names"] == list(JOINTS)
    assert header["robot_joint_names"] == list(ROBOT_JOINTS)
    assert header == json.loads(json.dumps(plan_header(plan)))
    assert not list(tmp_path.glob(".*.tmp"))  # the temporary file is gone


def test_opened_ties_round_trip_and_older_files_have_none(tmp_path):
    plan = _plan(task="coverall", tools={"left": "gripper", "right": "gripper"},
                 opened_ties=("zipper_top", "zipper_middle"),
                 events=(GraspEvent(0.5, "robot/left", "shoulder_right", "coverall", "grasp"),))
    _assert_same(load_plan(save_plan(plan, tmp_path / "plan.npz")), plan)
    entries = _entries(tmp_path / "plan.npz")
    header = _header(entries)
    del header["opened_ties"]  # as written before the field existed
    _write(tmp_path / "old.npz", _edit(entries, header))
    assert load_plan(tmp_path / "old.npz").opened_ties == ()


def test_round_trip_minimal_plan(tmp_path):
    plan = Plan(
        task="apron",
        variant="support",
        subject=subject_from_name("p5-female"),
        stance="0.9,-0.2,3.0",
        tools={},
        segment=0,
        times=np.array([0.0, 1e-3]),
        human_qpos=np.zeros((2, len(JOINTS))),
        robot_qpos=np.zeros((2, len(ROBOT_JOINTS)), dtype=np.float32),
        events=[(0, "human/right", "neck_left", "apron", "grasp")],
    )
    loaded = load_plan(save_plan(plan, tmp_path / "p.npz"))
    _assert_same(loaded, plan)
    assert loaded.history.shape == (0,) and not loaded.costs and loaded.feasible
    assert loaded.score == math.inf and loaded.safe
    assert loaded.scores is None and loaded.safety is None and loaded.checks is None


def test_save_replaces_atomically(tmp_path):
    path = tmp_path / "plan.npz"
    save_plan(_plan(variant="transfer"), path)
    save_plan(_plan(variant="support"), path)
    assert load_plan(path).variant == "support"
    assert [p.name for p in tmp_path.iterdir()] == ["plan.npz"]


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"costs": {"total": math.inf}}, r"costs\['total'\]"),
        ({"safety": {"safe": 1.0}}, "safety must be a SafetyReport or None"),
        ({"scores": {"S": 1.0}}, "scores must be a Scores or None"),
        ({"task": "helmet"}, "PPE item 'helmet'.*goggles"),
        ({"events": [(0.5, "robot/middle", "s", "p", "grasp")]}, "grasper 'robot/middle'"),
        ({"events": [(0.5, "robot/left", "s", "p", "pinch")]}, "action 'pinch'.*release"),
        ({"opened_ties": ("zipper_top", "zipper_top")}, "opened_ties must be distinct"),
        ({"opened_ties": ("",)}, "opened_ties must be distinct non-empty"),
    ],
)
def test_plan_rejects_what_a_file_could_not_hold(changes, match):
    with pytest.raises(DoffsimError, match=match):
        _plan(**changes)


def test_save_rejects_what_would_not_load(tmp_path):
    path = tmp_path / "plan.npz"
    with pytest.raises(InvalidValueError, match=r"events\[0\].part must be") as info:
        save_plan(_plan(events=[(0.5, "robot/right", "frame_front", "", "grasp")]), path)
    assert str(path) in str(info.value)
    assert not list(tmp_path.iterdir())


def test_save_errors(tmp_path):
    with pytest.raises(InvalidValueError, match="cannot write the plan"):
        save_plan(_plan(), tmp_path / "missing" / "plan.npz")
    with pytest.raises(InvalidValueError, match="save_plan needs a Plan; got dict"):
        save_plan({"task": "goggles"}, tmp_path / "plan.npz")
    with pytest.raises(InvalidValueError, match="path must be a str"):
        save_plan(_plan(), 42)
    with pytest.raises(InvalidValueError, match="path must be a str"):
        load_plan(None)


# Malformed files ----------------------------------------------------------------
def _change(header, field, value):
    """Sets (value) or deletes (None) a dotted field of a header."""
    *parents, last = field.split(".")
    obj = header
    for key in parents:
        obj = obj[int(key)] if isinstance(obj, list) else obj[key]
    if isinstance(obj, list):
        last = int(last)
    if value is None:
        del obj[last]
    else:
        obj[last] = value
    return header


HEADER_CASES = [
    ("schema", "doffsim.demonstration", "'schema' is 'doffsim.demonstration'; a plan has"),
    ("schema_version", 2, "schema_version 2 is newer .* Upgrade doffsim"),
    ("schema_version", "1", "'schema_version' must be an integer"),
    ("schema_version", None, "'schema_version' must be an integer >= 1; got None"),
    ("units", dict(UNITS, force="kN"), "'units'"),
    ("task", "helmet", "task .*'helmet'.*goggles"),
    ("task", None, "'task' is missing"),
    ("variant", "pull", "plan variant 'pull' does not exist. Available: support, transfer"),
    ("variant", 3, "'variant' must be a string; got 3"),
    ("subject", None, "'subject' is missing"),
    ("subject.seed", -3, "seed must be an integer >= 0"),
    ("subject.name", "", "name must be a non-empty"),
    ("subject.style.wobble", 1.0, "unknown: wobble"),
    ("subject.anthropometry.stature", "tall", "'subject.anthropometry.stature' must be"),
    ("subject.anthropometry.stature", 1e300, "'subject.anthropometry' is not a valid body"),
    ("subject.anthropometry.sex", "other", "not a valid body.*sex 'other'"),
    ("stance.theta", None, "'stance' must have the fields x, y, theta; missing: theta"),
    ("stance.x", "near", "'stance.x' must be an integer or a number"),
    ("tools.middle", "gripper", "arm 'middle' does not exist. Available: left, right"),
    ("tools.left", "hammer", "tool 'hammer' does not exist. Available: gripper, suction"),
    ("tools.left", 1, "'tools.left' must be a string"),
    ("tools", ["gripper"], "'tools' must be an object"),
    ("segment", -1, r"segment must be an index in \[0, 10000\]; got -1"),
    ("segment", 1.5, "'segment' must be an integer; got 1.5"),
    ("segment", True, "'segment' must be an integer; got True"),
    ("joint_names.0", "root_y", "'joint_names' lists the columns of 'human_qpos'"),
    ("joint_names", JOINTS[:-1], "this doffsim reads root_x"),
    ("robot_joint_names.1", "left_s0", "'robot_joint_names' lists the columns of 'robot_qpos'"),
    ("robot_joint_names", None, "'robot_joint_names' is missing"),
    ("events.0.grasper", "robot/middle", r"events\[0\].grasper 'robot/middle'.*robot/right"),
    ("events.0.action", "pinch", r"events\[0\].action 'pinch' is not valid"),
    ("events.0.time", 9.0, "event .* lies outside the plan's times"),
    ("events.0.time", "soon", r"'events\[0\].time' must be an integer or a number"),
    ("events.0.time", HUGE, r"'events\[0\].time' must be a finite number"),
    ("events.1.site", None, r"'events\[1\].site' is missing"),
    ("events.1.part", "", r"events\[1\].part must be a non-empty string"),
    ("events.0", [0.5, "robot/left"], r"'events\[0\]' must be an object"),
    ("events", {}, "'events' must be a list"),
    ("costs.total", "high", "'costs.total' must be an integer or a number"),
    ("costs.total", HUGE, "'costs.total' must be a finite number"),
    ("scores", [1.0], "'scores' must be an object"),
    ("safety.safe", True, "'safety.safe' must be an integer or a number; got True"),
    ("safety.safe", 1.0, "'safety' holds safe = 1.0, but the peak forces say unsafe: face"),
    ("safety.peak_force:chest", None, "lacks peak_force:chest"),
    ("scores.lambda", None, "'scores' lacks lambda"),
    ("checks.grasp_failures", 0.5, "'checks': grasp_failures must be a whole number"),
    ("checks", None, "'checks' is missing"),
    ("feasible", 1, "'feasible' must be true or false; got 1"),
    ("feasible", None, "'feasible' is missing"),
]


@pytest.mark.parametrize(("field", "value", "match"), HEADER_CASES)
def test_bad_header_fields(tmp_path, valid_file, field, value, match):
    entries = _entries(valid_file)
    header = _change(_header(entries), field, value)
    path = _write(tmp_path / "bad.npz", _edit(entries, header))
    with pytest.raises(InvalidValueError, match=match) as info:
        load_plan(path)
    assert str(path) in str(info.value)


def test_bad_subject_error_is_chained(tmp_path, valid_file):
    entries = _entries(valid_file)
    header = _change(_header(entries), "subject.anthropometry.stature", 2.0)
    with pytest.raises(InvalidValueError, match=r"not a valid body.*add up") as info:
        load_plan(_write(tmp_path / "bad.npz", _edit(entries, header)))
    assert isinstance(info.value.__cause__, InvalidValueError)
    assert "stature" in str(info.value.__cause__)


def test_plan_errors_are_chained(tmp_path, valid_file):
    entries = _entries(valid_file)
    header = _change(_header(entries), "variant", "pull")
    with pytest.raises(InvalidValueError, match=r"plan file .*: plan variant 'pull'") as info:
        load_plan(_write(tmp_path / "bad.npz", _edit(entries, header)))
    assert isinstance(info.value.__cause__, DoffsimError)


def _nan_at(name, index):
    values = getattr(_plan(), name).copy()
    values[index] = np.nan
    return values


ARRAY_CASES = [
    ({"times": None}, "the array entry 'times' is missing"),
    ({"human_qpos": None}, "the array entry 'human_qpos' is missing"),
    ({"robot_qpos": None}, "the array entry 'robot_qpos' is missing"),
    ({"history": None}, "the array entry 'history' is missing"),
    ({"times": np.linspace(0, 2, N).reshape(N, 1)}, r"entry 'times' must have shape \(n,\)"),
    ({"history": np.zeros((2, 2))}, r"entry 'history' must have shape \(k,\); got shape \(2, 2\)"),
    ({"human_qpos": np.zeros((N, 27))}, r"human_qpos must have shape \(5, 28\); got \(5, 27\)"),
    ({"robot_qpos": np.zeros((N, 7))}, r"robot_qpos must have shape \(5, 14\); got \(5, 7\)"),
    ({"times": np.linspace(0, 2, N + 1)}, r"human_qpos must have shape \(6, 28\)"),
    ({"times": np.array([0.0])}, r"times must be \(n,\) with n >= 2"),
    ({"times": _nan_at("times", 2)}, r"times must contain only finite values; got nan at index"),
    ({"human_qpos": _nan_at("human_qpos", (1, 3))}, r"human_qpos must contain only finite"),
    ({"robot_qpos": np.full((N, 14), np.inf)}, r"robot_qpos must contain only finite"),
    ({"history": np.array([1.0, -np.inf])}, r"history must contain only finite"),
    ({"times": np.array([0.0, 0.5, 0.5, 1.0, 2.0])}, r"times\[2\] = 0.5 follows times\[1\]"),
    ({"times": np.linspace(2, 0, N)}, "times must increase strictly"),
    ({"times": np.array(["0", "1", "2", "3", "4"])}, "'times' must hold real numbers; got dtype"),
    ({"robot_qpos": np.zeros((N, 14), dtype=bool)}, "'robot_qpos' must hold real numbers"),
    ({"history": np.zeros(3, dtype=complex)}, "'history' must hold real numbers"),
    ({"header.json": np.frombuffer(b"{not json", np.uint8)}, "'header.json' is not valid JSON"),
    ({"header.json": np.frombuffer(b'{"a": NaN}', np.uint8)}, "NaN is not a valid value"),
    ({"header.json": np.frombuffer(b'{"a": 1, "a": 2}', np.uint8)}, "duplicate key 'a'"),
    ({"header.json": np.frombuffer(b"[1]", np.uint8)}, "must hold a JSON object; got list"),
    ({"header.json": np.zeros(3, np.float64)}, "must be a 1-D uint8 array"),
    ({"header.json": None}, "has no 'header.json' entry .* Is it a doffsim plan"),
]


@pytest.mark.parametrize(("arrays", "match"), ARRAY_CASES)
def test_bad_arrays(tmp_path, valid_file, arrays, match):
    path = _write(tmp_path / "bad.npz", _edit(_entries(valid_file), **arrays))
    with pytest.raises(InvalidValueError, match=match) as info:
        load_plan(path)
    assert str(path) in str(info.value)


def test_not_plan_files(tmp_path, valid_file):
    missing = tmp_path / "nothing.npz"
    with pytest.raises(InvalidValueError, match=r"plan file .*nothing\.npz does not exist"):
        load_plan(missing)
    with pytest.raises(InvalidValueError, match="does not exist or is not a file"):
        load_plan(tmp_path)
    text = tmp_path / "text.npz"
    text.write_text("time,root_x\n0,1\n")
    with pytest.raises(InvalidValueError, match=r"is not a plan \(\.npz\) file"):
        load_plan(text)
    empty = tmp_path / "empty.npz"
    empty.write_bytes(b"")
    with pytest.raises(InvalidValueError, match="is not a plan"):
        load_plan(empty)
    npy = tmp_path / "array.npy"
    np.save(npy, np.zeros(3))
    with pytest.raises(InvalidValueError, match=r"single \.npy array, not a plan"):
        load_plan(npy)
    cut = tmp_path / "cut.npz"
    data = valid_file.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(InvalidValueError, match=r"is not a plan .* truncated"):
        load_plan(cut)
    pickled = tmp_path / "pickled.npz"
    with open(pickled, "wb") as f:
        np.savez(f, **_entries(valid_file), extra=np.array([{"a": 1}], dtype=object))
    with pytest.raises(InvalidValueError, match="entry 'extra' cannot be read"):
        load_plan(pickled)
    raw = tmp_path / "raw.npz"
    with zipfile.ZipFile(raw, "w") as z:
        z.writestr("notes.txt", "hello")
    with pytest.raises(InvalidValueError, match=r"'notes\.txt' is not a numpy"):
        load_plan(raw)


def test_demonstration_file_is_not_a_plan(tmp_path):
    from doffsim.demo import Demonstration, save_demonstration

    demo = Demonstration(
        task="goggles",
        subject=subject_from_name("p50-male"),
        stance=Stance(1.0, 0.0, math.pi),
        times=np.linspace(0.0, 1.0, 3),
        joint_names=("root_x",),
        human_qpos=np.zeros((3, 1)),
        part_names=(),
        part_poses=np.zeros((3, 0, 4, 4)),
    )
    path = save_demonstration(demo, tmp_path / "demo.npz")
    with pytest.raises(InvalidValueError, match=r"'doffsim\.demonstration'; a plan has"):
        load_plan(path)


def test_extra_entries_and_header_fields_are_ignored(tmp_path, valid_file):
    entries = _entries(valid_file)
    header = _header(entries)
    header["comment"] = "planned on a Tuesday"
    path = _write(tmp_path / "extra.npz", _edit(entries, header, notes=np.zeros(3)))
    _assert_same(load_plan(path), _plan())


def test_io_modules_never_pickle():
    import doffsim.npzio
    import doffsim.plan.io

    for module in (doffsim.npzio, doffsim.plan.io):
        assert "import pickle" not in Path(module.__file__).read_text()
    assert "allow_pickle=False)" in Path(doffsim.npzio.__file__).read_text()


def test_npzio_imports_first():
    """doffsim.npzio imports on its own (doffsim.demo imports it; no import cycle)."""
    result = subprocess.run(
        [sys.executable, "-c", "import doffsim.npzio, doffsim.plan.io"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr


# Fuzzing --------------------------------------------------------------------------
def _must_be_clean(path):
    """load_plan fails with a DoffsimError or returns a plan that saves again."""
    try:
        plan = load_plan(path)
    except DoffsimError:
        return
    assert isinstance(plan, Plan)
    _assert_same(load_plan(save_plan(plan, path)), plan)


@pytest.fixture(scope="module")
def fuzz_dir():
    with tempfile.TemporaryDirectory() as folder:
        yield Path(folder)


FUZZ = settings(
    max_examples=50, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


@FUZZ
@given(
    data=st.one_of(
        st.binary(max_size=2000),
        st.tuples(st.sampled_from([b"PK\x03\x04", b"\x93NUMPY", b"PK\x05\x06"]), st.binary()).map(
            b"".join
        ),
    )
)
def test_fuzz_random_bytes(fuzz_dir, data):
    path = fuzz_dir / "bytes.npz"
    path.write_bytes(data)
    _must_be_clean(path)


@FUZZ
@given(cut=st.floats(0.0, 1.0, exclude_max=True))
def test_fuzz_truncation(fuzz_dir, valid_file, cut):
    data = valid_file.read_bytes()
    path = fuzz_dir / "cut.npz"
    path.write_bytes(data[: int(cut * len(data))])
    with pytest.raises(DoffsimError):
        load_plan(path)


@FUZZ
@given(
    flips=st.lists(
        st.tuples(st.floats(0, 1, exclude_max=True), st.integers(1, 255)), min_size=1, max_size=4
    )
)
def test_fuzz_byte_flips(fuzz_dir, valid_file, flips):
    data = bytearray(valid_file.read_bytes())
    for where, xor in flips:
        data[int(where * len(data))] ^= xor
    path = fuzz_dir / "flipped.npz"
    path.write_bytes(bytes(data))
    _must_be_clean(path)


JSON = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(-(10**30), 10**30)
    | st.floats(allow_nan=False)
    | st.text(max_size=12)
    | st.sampled_from(["goggles", "support", "robot/left", "release", "gripper", "left"]),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4)
    ),
    max_leaves=8,
)


def _paths(obj, prefix=()):
    """Every (container path, key) in a JSON value."""
    if isinstance(obj, dict):
        for key, value in obj.items():
            yield (*prefix, key)
            yield from _paths(value, (*prefix, key))
    elif isinstance(obj, list):
        for i, value in enumerate(obj):
            yield (*prefix, i)
            yield from _paths(value, (*prefix, i))


@FUZZ
@given(data=st.data())
def test_fuzz_header_mutations(fuzz_dir, valid_file, data):
    entries = _entries(valid_file)
    header = _header(entries)
    for _ in range(data.draw(st.integers(1, 3))):
        *parents, last = data.draw(st.sampled_from(list(_paths(header))))
        obj = header
        for key in parents:
            obj = obj[key]
        if data.draw(st.booleans()):
            obj[last] = data.draw(JSON)
        elif isinstance(obj, dict):
            del obj[last]
        else:
            obj.pop(last)
    text = json.dumps(header)
    if data.draw(st.booleans()):  # and sometimes damage the text itself
        i = data.draw(st.integers(0, len(text)))
        text = text[:i] + data.draw(st.text(max_size=3)) + text[i + 1 :]
    entries["header.json"] = np.frombuffer(text.encode("utf-8"), dtype=np.uint8)
    _must_be_clean(_write(fuzz_dir / "header.npz", entries))


@FUZZ
@given(data=st.data())
def test_fuzz_array_shapes(fuzz_dir, valid_file, data):
    entries = _entries(valid_file)
    name = data.draw(st.sampled_from(sorted(entries)))
    shape = data.draw(st.lists(st.integers(0, 7), max_size=3).map(tuple))
    dtype = data.draw(st.sampled_from([np.float64, np.float32, np.int64, np.bool_, np.uint8, "U3"]))
    values = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1))).normal(size=shape)
    values = np.clip(values, -1.7, 1.7) * data.draw(st.sampled_from([1.0, 1e-300, 1e200, 1e308]))
    if dtype != np.float64:
        values = np.clip(values, -5, 5)
    if dtype == np.uint8:
        values = np.abs(values) * 50
    entries[name] = values.astype(dtype)
    _must_be_clean(_write(fuzz_dir / "shape.npz", entries))


@FUZZ
@given(data=st.data())
def test_fuzz_nan_injection(fuzz_dir, valid_file, data):
    entries = _entries(valid_file)
    name = data.draw(st.sampled_from(ARRAYS))
    values = entries[name].copy()
    flat = values.reshape(-1)
    flat[data.draw(st.integers(0, flat.size - 1))] = data.draw(
        st.sampled_from([np.nan, np.inf, -np.inf])
    )
    entries[name] = values
    with pytest.raises(InvalidValueError, match=f"{name} must contain only finite"):
        load_plan(_write(fuzz_dir / "nan.npz", entries))
