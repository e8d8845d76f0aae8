"""docs/python.md's examples run as written (each ```python block in a fresh folder, under the
interpreter running this test), and its set-up line makes `import jamdem` work."""
import os
import pathlib
import re
import subprocess
import sys

import pytest

DOCS = pathlib.Path(os.environ.get("JAMDEM_DOCS", pathlib.Path(__file__).parents[2] / "docs"))
TEXT = (DOCS / "python.md").read_text()
BLOCKS = re.findall(r"^```python\n(.*?)^```$", TEXT, re.S | re.M)


def test_the_page_has_its_examples():
    assert len(BLOCKS) >= 5
    assert any("biaxial_increment" in b for b in BLOCKS)  # the paper's protocol
    assert any("deform" in b for b in BLOCKS)  # the cyclic compaction
    assert any("savefig" in b for b in BLOCKS)  # the picture


@pytest.mark.parametrize("k", range(len(BLOCKS)))
def test_example_runs_as_written(k, tmp_path):
    code = BLOCKS[k]
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, f"example {k} failed:\n{code}\n--- stderr:\n{out.stderr}"
    assert out.stdout.strip(), "an example prints what it found"
    if "savefig" in code:
        png = tmp_path / "packing.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10000
    if "same bits" in code:
        assert "same bits after resuming on another backend: True" in out.stdout


def test_the_set_up_line_makes_import_work(tmp_path):
    line = re.search(r"^```sh\n(export PYTHONPATH=.*)\n```", TEXT, re.M).group(1)
    root = DOCS.parent
    built = pathlib.Path(os.environ["PYTHONPATH"].split(os.pathsep)[0])
    if built != root / "build" / "python":
        pytest.skip(f"the module is built in {built}, not in the root's build/ the line names")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    out = subprocess.run(["bash", "-c", f'{line} && /usr/bin/python3 -c "import jamdem; print(jamdem.__file__)"'],
                         cwd=root, env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert str(root / "build" / "python" / "jamdem") in out.stdout
