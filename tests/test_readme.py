"""The README's example runs and does what it says."""

import contextlib
import io
import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def python_blocks(text: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


def test_readme_example_runs_rounds_and_prints_node_state():
    blocks = python_blocks(README.read_text())
    assert len(blocks) == 1
    namespace: dict = {}
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(blocks[0], str(README), "exec"), namespace)
    result, node = namespace["result"], namespace["node"]
    assert result.converged, result
    assert node.object == 1 and node.contact is not None and len(node.chi2) == 3
    assert node.chi3 == result.rounds
    lowest = min((n for n in namespace["net"].nodes if n.object == 1), key=lambda n: n.chi1[2])
    assert lowest.id == node.id, "the README names the ball's lowest vertex"
    assert "converged" in out.getvalue()


def test_readme_gives_the_two_commands():
    text = README.read_text()
    assert "dynnet run paper --out out/paper" in text
    assert "python -m pytest" in text
