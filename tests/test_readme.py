"""The README's library example runs as written (in a scratch folder with data/ beside it)."""

import os
import re
import shutil

import pytest

from conftest import ROOT


@pytest.mark.slow
def test_library_example_runs(tmp_path, monkeypatch):
    text = (ROOT / "README.md").read_text()
    code = re.search(r"## Library.*?```python\n(.*?)```", text, re.S).group(1)
    shutil.copytree(ROOT / "data", tmp_path / "data")
    os.makedirs(tmp_path / "out")
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "README.md", "exec"), {})
    assert (tmp_path / "out" / "spot_bumpy.glb").stat().st_size > 0
