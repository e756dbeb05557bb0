"""Property-based test of the README's promise: bad input is one line, exit status 2, no traceback.

Every built-in mission is mutated (keys deleted, values of the wrong type, NaN / inf, 0, negative
and huge numbers, empty and ragged arrays, unknown keys, unicode, a ``type`` switched to another
variant of its tagged union, a ``[mavlink]`` key set to an odd value) and run in-process through
the CLI's ``main`` with ``--iterations 1 --json``. Each case must end in one of two ways:

* exit 0 with one standard (finite) JSON object on stdout, or
* exit 2 with exactly one line on stderr that names the mission file and the key,

and never with a traceback (any exception out of ``main`` fails the test) nor beyond the
per-example deadline.

CI runs a bounded number of examples (``BMO3D_FUZZ_EXAMPLES``, default 40, well under a minute on
two cores). A longer run::

    BMO3D_FUZZ_EXAMPLES=2000 pytest tests/test_mission_fuzz.py -s

prints how many cases ran and how they ended.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import io
import json
import math
import os
import re
import sys
import tomllib
from collections import Counter
from datetime import timedelta

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bmo3d.cli.app import main
from bmo3d.mission.fields import FieldCfg, MotionCfg
from bmo3d.mission.load import builtin_missions
from bmo3d.mission.mavlink_cfg import GeofenceCfg, MavlinkCfg

EXAMPLES = int(os.environ.get("BMO3D_FUZZ_EXAMPLES", "40"))
VERBOSE = os.environ.get("BMO3D_FUZZ_VERBOSE", "") not in ("", "0")
MISSIONS = {name: tomllib.loads(path.read_text()) for name, path in builtin_missions().items()}
#: Every tag of the typed tables' unions (field types, motion types) and of the other ``type`` keys.
TAGS = sorted({*FieldCfg.variants, *MotionCfg.variants, "bflybot", "quadrotor", "point", "stop", "comms"})
#: Keys of the ``[mavlink]`` table and its geofence, and a typo of each kind.
MAVLINK_KEYS = sorted(
    {f.name for f in dataclasses.fields(MavlinkCfg)}
    | {f"geofence.{f.name}" for f in dataclasses.fields(GeofenceCfg)}
    | {"carot_s", "geofence.x"}
)
OUTCOMES: Counter = Counter()
FINDINGS: list[str] = []

#: Values that replace a key's value: wrong types, non-finite, 0, negative, huge, empty and ragged.
ODD_VALUES = [
    0,
    -1,
    1,
    2,
    0.0,
    -0.5,
    0.5,
    1e-320,
    1e6,
    1e300,
    -1e300,
    2**63 - 1,
    float("nan"),
    float("inf"),
    float("-inf"),
    True,
    False,
    "",
    "no",
    "true",
    "1",
    "\u00e9\u6f22\u5b57\U0001f98b",
    "a\u0000b",
    [],
    [0],
    [1.0, 2.0],
    [[1.0], [1.0, 2.0]],
    [float("nan"), 1.0],
    ["x", 1],
    [[]],
    {},
    {"bogus": 1},
]


# --- a small TOML writer (inline tables keep it short; nan and inf are TOML) ---------------------
def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # JSON string escapes are valid TOML basic-string escapes
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_toml(v)}" for k, v in value.items()) + "}"
    raise TypeError(value)


def dumps(table: dict) -> str:
    return "".join(f"{json.dumps(k)} = {_toml(v)}\n" for k, v in table.items())


def _paths(node, prefix=()):
    """Every (path, value) in a mission table: tables, list items and leaves."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield prefix + (k,), v
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield prefix + (i,), v
            yield from _paths(v, prefix + (i,))


def _parent(root, path):
    node = root
    for p in path[:-1]:
        node = node[p]
    return node


@st.composite
def mutated_missions(draw):
    name = draw(st.sampled_from(sorted(MISSIONS)))
    data = copy.deepcopy(MISSIONS[name])
    notes = []
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p, _ in _paths(data)]
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = _parent(data, path)
        kind = draw(
            st.sampled_from(
                ["delete", "replace", "replace", "replace", "unknown", "scale", "unicode", "tag", "mavlink"]
            )
        )
        old = parent[path[-1]]
        if kind == "tag":  # another variant of the union (or a vehicle, fault kind) in some "type" key
            typed = [p for p in paths if p[-1] == "type"]
            if not typed:
                continue
            path = draw(st.sampled_from(typed))
            _parent(data, path)["type"] = draw(st.sampled_from(TAGS))
        elif kind == "mavlink":
            key = draw(st.sampled_from(MAVLINK_KEYS))
            table = data.setdefault("mavlink", {})
            if key.startswith("geofence.") and isinstance(table, dict):
                table, key = table.setdefault("geofence", {}), key.split(".", 1)[1]
            if not isinstance(table, dict):  # an earlier mutation replaced the table
                continue
            table[key] = copy.deepcopy(draw(st.sampled_from(ODD_VALUES)))
            path = ("mavlink", key)
        elif kind == "delete":
            del parent[path[-1]]
        elif kind == "replace":
            parent[path[-1]] = copy.deepcopy(draw(st.sampled_from(ODD_VALUES)))  # later mutations edit it
        elif kind == "scale" and isinstance(old, (int, float)) and not isinstance(old, bool):
            parent[path[-1]] = type(old)(old * draw(st.sampled_from([-1, 0, 10, 1000, 10**6])))
        elif kind == "unicode":
            parent[path[-1]] = draw(st.text(min_size=0, max_size=8))
        else:  # an unknown key in the table that holds this one (or in this table)
            table = old if isinstance(old, dict) else parent if isinstance(parent, dict) else None
            if table is None:
                continue
            table[draw(st.sampled_from(["bogus", "Count", "sizee", "\u00fcber"]))] = 1
        notes.append(f"{kind} {'.'.join(map(str, path))}")
    return name, data, notes


def _run(argv) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse
            code = exc.code if isinstance(exc.code, int) else 2
    return code, out.getvalue(), err.getvalue()


def _no_constants(token):
    raise ValueError(f"non-standard JSON constant {token}")


#: ``bmo3d: FILE: KEY: message``: the key is a dotted path (``field.sources[0].motion.axis``).
KEY = r"[A-Za-z_\u00c0-\uffff][\w\u00c0-\uffff-]*(\[\d+\])*(\.[\w\u00c0-\uffff-]+(\[\d+\])*)*"


def check_outcome(path: str, code: int, out: str, err: str, notes) -> str:
    """Assert the promise for one run; return how it ended."""
    if code == 0:
        summary = json.loads(out, parse_constant=_no_constants)
        assert isinstance(summary, dict) and summary["iterations"] == 1, notes
        return "ran"
    assert code == 2, f"exit {code} for {notes}: {err[-2000:]}"
    lines = err.splitlines()
    assert len(lines) == 1, f"{notes}: expected one line on stderr, got {len(lines)}:\n{err[-2000:]}"
    line = lines[0]
    assert line.startswith(f"bmo3d: {path}: "), f"{notes}: the line does not name the file: {line}"
    rest = line[len(f"bmo3d: {path}: ") :]
    assert re.match(KEY + ": ", rest) or rest.startswith("not valid TOML"), (
        f"{notes}: the line does not name the key: {line}"
    )
    return "refused"


@pytest.mark.slow
@settings(
    max_examples=EXAMPLES,
    deadline=timedelta(seconds=60),
    derandomize=EXAMPLES <= 100,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.function_scoped_fixture],
)
@given(case=mutated_missions())
def test_mutated_missions_run_or_are_refused_in_one_line(case, tmp_path_factory):
    name, data, notes = case
    path = tmp_path_factory.mktemp("fuzz") / f"{name}.toml"
    try:
        path.write_text(dumps(data), encoding="utf-8")
    except UnicodeEncodeError:  # a lone surrogate from st.text(): not a file anyone can write
        return
    if VERBOSE:  # BMO3D_FUZZ_VERBOSE=1: each case before it runs (to find one that hangs)
        print(f"mission fuzz case: {name} {notes}", file=sys.__stderr__, flush=True)
    code, out, err = _run(["run", str(path), "--iterations", "1", "--json"])
    outcome = check_outcome(str(path), code, out, err, (name, notes))
    OUTCOMES[outcome] += 1
    if outcome == "refused":
        FINDINGS.append(err.strip())
    if EXAMPLES > 100 and sum(OUTCOMES.values()) % 100 == 0:  # a long run shows where it is (with -s)
        print(f"mission fuzz: {dict(OUTCOMES)}", file=sys.__stderr__, flush=True)


@pytest.fixture(scope="module", autouse=True)
def _report():
    """A tight budget for the fuzz: what is estimated to take more than 10 s an iteration or 2 GiB
    is refused in one line, and the deadline catches an estimate that is too low."""
    from bmo3d.core import budget as config

    saved = config.MAX_ITERATION_S, config.MAX_RUN_S, config.MEMORY_LIMIT
    config.MAX_ITERATION_S, config.MAX_RUN_S, config.MEMORY_LIMIT = 10.0, 60.0, 2.0 * 2**30
    yield
    config.MAX_ITERATION_S, config.MAX_RUN_S, config.MEMORY_LIMIT = saved
    if OUTCOMES:
        print(
            f"\nmission fuzz: {sum(OUTCOMES.values())} cases, {OUTCOMES['ran']} ran (exit 0, finite JSON), "
            f"{OUTCOMES['refused']} refused in one line (exit 2)"
        )


@pytest.mark.parametrize(
    "content, expected",
    [
        (b'name = "x"\n\xff\xfe\x00garbage', "not UTF-8"),
        (b"a = " + b"[" * 5000 + b"]" * 5000, "nested too deeply"),
        (b"a = {" * 3000 + b"}" * 3000, "nested too deeply"),
        (
            b'[vehicles]\ntype = "point"\ncount = 4\n[field]\ntype = "lamps"\nx = ' + b"[" * 40 + b"]" * 40,
            "nested more than 32 deep",
        ),
    ],
)
def test_unreadable_mission_files_are_one_line(tmp_path, content, expected):
    path = tmp_path / "bad.toml"
    path.write_bytes(content)
    code, out, err = _run(["run", str(path), "--iterations", "1"])
    assert code == 2 and len(err.splitlines()) == 1 and expected in err and str(path) in err, err
