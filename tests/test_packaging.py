"""The installed package, not only the source tree, carries the manifest schemas and the CLI."""
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_wheel_ships_the_schemas_and_they_load_from_it(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    for name in ("pipeline", "dem", "raw_schema", "reports"):
        shutil.copytree(ROOT / name, src / name, ignore=shutil.ignore_patterns("__pycache__"))
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp_path / "dist"), str(src)],
        check=True, capture_output=True,
    )
    (wheel,) = (tmp_path / "dist").glob("*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "raw_schema/flume-run-1.schema.json" in names
    assert "raw_schema/flume-campaign-1.schema.json" in names
    assert "reports/page.html" in names and "reports/style.css" in names
    assert any(n.endswith("entry_points.txt") for n in names)
    assert {"pipeline/cli/__init__.py", "pipeline/cli/__main__.py", "pipeline/cli/common.py"} <= set(names)
    (entry_points,) = (n for n in names if n.endswith("entry_points.txt"))
    assert "pipeline = pipeline.cli:main" in zipfile.ZipFile(wheel).read(entry_points).decode()
    # load the schema from the unpacked wheel alone (-S: no site-packages, no editable install)
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    probe = "import raw_schema; print(raw_schema.load('flume-run-1')['properties']['schema']['const'])"
    out = subprocess.run([sys.executable, "-S", "-c", probe], cwd=tmp_path, env={"PYTHONPATH": str(site)},
                         check=True, capture_output=True, text=True).stdout
    assert out.strip() == "flume-run/1"
