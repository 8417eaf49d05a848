"""CI proves the README: .ci/run runs exactly the README's test command."""
import re

from arena_sim.params import REPO_ROOT


def test_ci_runs_the_readme_test_command():
    readme = (REPO_ROOT / "README.md").read_text()
    block = re.search(r"## Set up and test\s+```bash\n(.+?)\n```", readme, re.S)
    assert block, "README lacks the 'Set up and test' command block"
    command = block.group(1).strip()
    ci = (REPO_ROOT / ".ci" / "run").read_text()
    assert command in ci.splitlines()
