"""The README's Python example runs as written, and its two set-up commands are the ones CI uses."""

import re
import subprocess
import sys

from helpers import ROOT

import bmo3d

README = (ROOT / "README.md").read_text()


def test_the_python_api_example_runs():
    section = README.split("## Python API", 1)[1]
    found = re.search(r"```python\n(.*?)```", section, re.S)
    assert found, "no Python block in the README's Python API section"
    code = found.group(1)
    namespace: dict = {}
    exec(compile(code, "README.md (Python API)", "exec"), namespace)
    assert namespace["record"].positions.shape == (12, 3)
    assert len(namespace["sim"].records) == 1


def test_the_top_level_names_resolve_and_import_bmo3d_stays_light():
    assert set(bmo3d.__all__) == {*bmo3d._EXPORTS, "__version__"}
    section = README.split("## Python API", 1)[1].split("\n## ", 1)[0]
    for name in bmo3d.__all__:
        assert getattr(bmo3d, name) is not None, name
        assert name in section, f"{name} is not in the README's Python API section"
    code = "import sys, bmo3d; print(sorted(m for m in sys.modules if m.startswith(('numpy', 'mujoco', 'bmo3d.'))))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "['bmo3d._lazy']"  # only the lazy-export helper (the standard library alone)


def test_readme_starts_with_the_two_commands_and_ci_runs_the_second():
    found = re.search(r"```\n(.*?)```", README, re.S)
    assert found, "no command block in the README"
    first_block = found.group(1).strip().splitlines()
    assert first_block == ["pip install . && bmo3d run", "pip install '.[test]' && pytest"]
    ci = (ROOT / ".ci" / "run").read_text()
    assert first_block[1] in ci
