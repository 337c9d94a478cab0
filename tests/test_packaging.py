"""Packaging and project metadata: the wheel, the version's one home, CITATION.cff, CHANGELOG.md.

The wheel test builds rotdisp's wheel from a copy of the sources (no build isolation: the test
extra's setuptools, so nothing is downloaded) and installs it with ``--no-deps`` into a fresh
virtual environment without pip, driven by this environment's pip (``pip --python``). The fresh
environment sees this one's site-packages through a ``.pth`` line, for the dependencies only: a
path line in a ``.pth`` file adds the folder to ``sys.path`` after the environment's own
site-packages and does not run that folder's ``.pth`` files, so this checkout's editable install
is not active there and ``rotdisp`` is imported from the wheel (checked).
"""

from __future__ import annotations

import copy
import email
import json
import re
import shutil
import subprocess
import sys
import sysconfig
import tomllib
import zipfile
from pathlib import Path

import jsonschema
import yaml

import rotdisp

REPO = Path(__file__).resolve().parents[1]
#: the Citation File Format 1.2.0 schema, ``schema.json`` of citation-file-format/citation-file-format
#: at tag 1.2.0 (commit 396f738fb025b1d8acdb02a56ffc923f95dc8999), CC-BY-4.0
CFF_SCHEMA = Path(__file__).parent / "data" / "cff-1.2.0-schema.json"
#: the title of the paper rotdisp implements, as the specification's paper file gives it
PAPER_TITLE = "Modelling axial dispersion of granular material in inclined rotating cylinders with bulk flow"


def _pyproject() -> dict:
    return tomllib.loads((REPO / "pyproject.toml").read_text())


def _cff_validator() -> jsonschema.Draft7Validator:
    schema = json.loads(CFF_SCHEMA.read_text())
    return jsonschema.Draft7Validator(schema, format_checker=jsonschema.Draft7Validator.FORMAT_CHECKER)


def test_citation_cff_is_valid_against_the_cff_1_2_schema():
    cff = yaml.safe_load((REPO / "CITATION.cff").read_text())
    errors = [f"{'/'.join(map(str, e.path))}: {e.message}" for e in _cff_validator().iter_errors(cff)]
    assert errors == []
    assert cff["cff-version"] == "1.2.0"
    assert PAPER_TITLE in " ".join(cff["message"].split())  # the paper, by its title
    assert "version" not in cff  # pyproject.toml is the version's one home


def test_the_cff_check_can_fail():
    """The schema check rejects a file without authors and one with a field CFF does not have."""
    cff = yaml.safe_load((REPO / "CITATION.cff").read_text())
    no_authors = {k: v for k, v in cff.items() if k != "authors"}
    invented = copy.deepcopy(cff) | {"journal": "Made-up Journal"}
    validator = _cff_validator()
    assert any("authors" in e.message for e in validator.iter_errors(no_authors))
    assert any("journal" in e.message for e in validator.iter_errors(invented))


def test_version_has_one_home_and_the_changelog_names_it():
    version = _pyproject()["project"]["version"]
    assert rotdisp.__version__ == version  # read from the installed metadata, i.e. pyproject.toml
    releases = re.findall(r"^## \[(\d+\.\d+\.\d+)\] - \d{4}-\d{2}-\d{2}$", (REPO / "CHANGELOG.md").read_text(), re.M)
    assert releases and releases[0] == version  # the newest release section is this version


def test_snakemake_is_an_extra_not_a_dependency():
    project = _pyproject()["project"]
    assert not any(dep.lower().startswith("snakemake") for dep in project["dependencies"])
    assert any(dep.startswith("snakemake") for dep in project["optional-dependencies"]["workflow"])


def test_wheel_installs_and_runs_in_a_fresh_venv(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy2(REPO / name, src / name)
    shutil.copytree(REPO / "rotdisp", src / "rotdisp", ignore=shutil.ignore_patterns("__pycache__", "*.nb[ic]"))
    dist = tmp_path / "dist"
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "--no-input"]
    subprocess.run(
        [*pip, "wheel", "--no-deps", "--no-build-isolation", "--wheel-dir", str(dist), str(src)],
        check=True,
        capture_output=True,
        text=True,
    )
    (wheel,) = dist.glob("rotdisp-*.whl")
    version = _pyproject()["project"]["version"]
    assert wheel.name.startswith(f"rotdisp-{version}-")
    with zipfile.ZipFile(wheel) as zf:
        meta = email.message_from_bytes(zf.read(f"rotdisp-{version}.dist-info/METADATA"))
        assert f"rotdisp-{version}.dist-info/licenses/LICENSE" in zf.namelist()
    assert meta["License-Expression"] == "MIT"
    assert all("extra ==" in req for req in meta.get_all("Requires-Dist") if req.lower().startswith("snakemake"))

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    python = venv / "bin" / "python"
    site = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    ours = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    Path(site, "_rotdisp_test_deps.pth").write_text("\n".join(sorted(ours)) + "\n")
    subprocess.run(
        [*pip, "--python", str(python), "install", "--no-deps", "--no-index", "--ignore-installed", str(wheel)],
        check=True,
        capture_output=True,
        text=True,
    )

    where = subprocess.run(
        [str(python), "-c", "import rotdisp; print(rotdisp.__file__); print(rotdisp.__version__)"],
        check=True,
        capture_output=True,
        text=True,
        cwd=tmp_path,
    ).stdout.split()
    assert Path(where[0]).is_relative_to(venv) and where[1] == version
    out = subprocess.run([str(venv / "bin" / "rotdisp"), "--help"], capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    for command in ("mc", "dem", "dem-analyse", "query"):
        assert command in out.stdout
    out = subprocess.run([str(venv / "bin" / "rotdisp"), "--version"], capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 0 and out.stdout.strip() == f"rotdisp {version}"
