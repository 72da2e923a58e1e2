"""README's fmpy example (tests/python/readme_example.py, which tests/readme.rs
holds equal to the README's snippet) runs and prints exactly what the README
says it prints: named final values, not a bare tuple."""

import re
import subprocess
import sys

from fmu_host import ROOT


def test_readme_fmpy_example_prints_what_the_readme_shows(fmu_path):
    readme = (ROOT / "README.md").read_text()
    m = re.search(r"<!-- /python-example -->\n\nprints\n\n```text\n(.*?)```\n", readme, re.S)
    assert m, "README shows no output after the fmpy example"
    run = subprocess.run(
        [sys.executable, str(ROOT / "tests" / "python" / "readme_example.py")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    )
    assert run.stdout == m.group(1), (
        "the fmpy example prints something else than the README shows:\n" + run.stdout
    )
    # Named values, one per output: the example is about reading results by name.
    for name in ("ee.x", "ee.y", "rho", "vehicle.x", "tau_x"):
        assert re.search(rf"^\s*{re.escape(name)} = ", run.stdout, re.M), name
