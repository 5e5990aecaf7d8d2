"""CI runs the README's install and test commands verbatim: keep the two in step."""

import re

from conftest import REPO


def _ci_commands() -> list[str]:
    text = (REPO / ".ci" / "run").read_text()
    tail = text.split("# --- the README's commands", 1)[1].splitlines()[1:]
    return [line.strip() for line in tail if line.strip() and not line.startswith("#")]


def test_readme_setup_commands_match_ci():
    readme = (REPO / "README.md").read_text()
    block = re.search(r"## Set up.*?```bash\n(.*?)```", readme, re.S).group(1)
    commands = [c.strip() for c in block.splitlines() if c.strip()]
    assert commands == _ci_commands() == ['pip install -e ".[all]"', "pytest"]


def test_readme_names_the_main_command():
    assert "topoik demo" in (REPO / "README.md").read_text()


def test_readme_python_example_runs_penetration_free():
    readme = (REPO / "README.md").read_text()
    code = re.search(r"## Python.*?```python\n(.*?)```", readme, re.S).group(1)
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)  # the example asserts its own audit
    assert max(namespace["ik"].last_result.residuals.values()) < 0.01
