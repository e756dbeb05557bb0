"""The README's Python example runs as written, and its two set-up commands are the ones CI uses."""

import re
from pathlib import Path

README = (Path(__file__).resolve().parents[1] / "README.md").read_text()


def test_the_python_api_example_runs():
    section = README.split("## Python API", 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    namespace: dict = {}
    exec(compile(code, "README.md (Python API)", "exec"), namespace)
    assert namespace["record"].positions.shape == (12, 3)
    assert len(namespace["sim"].records) == 1


def test_readme_starts_with_the_two_commands_and_ci_runs_the_second():
    first_block = re.search(r"```\n(.*?)```", README, re.S).group(1).strip().splitlines()
    assert first_block == ["pip install . && bmo3d run", "pip install '.[test]' && pytest"]
    ci = (Path(__file__).resolve().parents[1] / ".ci" / "run").read_text()
    assert first_block[1] in ci
