import contextlib
import io
import re
from pathlib import Path

README = Path(__file__).resolve().parents[2] / "README.md"


def test_the_readme_example_runs_one_random_episode_to_its_end():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), re.S)
    (example,) = [b for b in blocks if "parallel_env" in b]
    assert len(example.strip().splitlines()) == 10
    namespace: dict = {}
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(example, "README.md", "exec"), namespace)
    env = namespace["env"]
    assert env.agents == [] and set(namespace["returns"]) == {"agent_0", "agent_1"}
    assert "(288, 288, 3)" in out.getvalue()
