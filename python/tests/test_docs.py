"""docs/python.md's walk-through runs as written: its ```python blocks, in order, in
one namespace, from the repository root."""

import os
import re

from conftest import ROOT


def test_walk_through_runs(tmp_path):
    text = (ROOT / "docs" / "python.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert len(blocks) >= 5
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        namespace = {"__name__": "walk_through", "OUT_DIR": str(tmp_path)}
        for i, block in enumerate(blocks):
            try:
                exec(compile(block, f"docs/python.md block {i + 1}", "exec"), namespace)
            except Exception as e:
                raise AssertionError(f"docs/python.md block {i + 1} fails: {e!r}\n{block}") from e
    finally:
        os.chdir(cwd)
