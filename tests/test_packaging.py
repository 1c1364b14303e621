"""The project's declared dependencies cover what its code imports.

A fresh machine gets only what `pyproject.toml` declares (README: `pip install -e '.[test]'`).
A module imported by the package, the workflow or the benchmarks but installed by hand on a
developer's machine passes every test there and fails on the next fresh one.
"""
from __future__ import annotations

import ast
import re
import sys
import tomllib
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: where each group of files must find its imports: the package's own dependencies, or those
#: plus an extra (the workflow's Snakemake, the tests' pytest)
SOURCES = {
    "src/mpsflow": (),
    "workflow": ("workflow",),
    "benchmarks": (),
    "tests": ("test",),
}


def _imported_modules(path: Path) -> set[str]:
    """Top-level names of the absolute imports of one Python file (or a Snakemake file, whose
    Python lines are read where they parse: its imports are at the top)."""
    text = path.read_text()
    try:
        tree = ast.parse(text)
    except SyntaxError:  # a .smk file: keep its import lines
        lines = [ln for ln in text.splitlines() if re.match(r"(import|from)\s+\w", ln)]
        tree = ast.parse("\n".join(lines))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def _requirement_name(req: str) -> str:
    return re.split(r"[<>=!~;\[ ]", req, maxsplit=1)[0].strip().lower().replace("_", "-")


def _declared(extras: tuple[str, ...]) -> set[str]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    reqs = list(project["dependencies"])
    for extra in extras:
        reqs += project["optional-dependencies"][extra]
    return {_requirement_name(r) for r in reqs}


def _local_modules() -> set[str]:
    """Modules of this repository itself (the package, test helpers, workflow script helpers)."""
    local = {"mpsflow"}
    for folder in ("tests", "tests/workflow", "workflow/scripts", "benchmarks"):
        local.update(p.stem for p in (ROOT / folder).glob("*.py"))
    return local


def test_every_third_party_import_is_a_declared_dependency():
    dists = metadata.packages_distributions()
    local = _local_modules()
    missing = []
    for folder, extras in SOURCES.items():
        declared = _declared(extras)
        files = [p for p in (ROOT / folder).rglob("*") if p.suffix in (".py", ".smk")]
        files += [ROOT / "Snakefile"] if folder == "workflow" else []
        assert files, folder
        for path in files:
            for mod in sorted(_imported_modules(path)):
                if mod in sys.stdlib_module_names or mod in local or mod == "__future__":
                    continue
                # installed, and by a distribution this group may rely on
                owners = {d.lower().replace("_", "-") for d in dists.get(mod, [])}
                if not owners & declared:
                    missing.append(f"{path.relative_to(ROOT)} imports {mod!r} "
                                   f"(installed by {sorted(owners) or 'nothing'}); declared for "
                                   f"{folder}: {sorted(declared)}")
    assert not missing, "\n".join(missing)


def test_the_check_sees_an_undeclared_import(tmp_path):
    """The scan finds imports in both Python and Snakemake files (so the test above can fail)."""
    (tmp_path / "a.py").write_text("import os\nfrom pyamg.aggregation import x\nfrom . import y\n")
    (tmp_path / "b.smk").write_text("import yaml\nrule a:\n    output: 'x'\n")
    assert _imported_modules(tmp_path / "a.py") == {"os", "pyamg"}
    assert _imported_modules(tmp_path / "b.smk") == {"yaml"}
    assert "pyamg" in _declared(())


def test_the_conda_environment_lists_the_package_dependencies():
    """`snakemake --sdm conda` builds its environment from workflow/envs/mpsflow.yaml, which
    then pip-installs the package: every dependency pyproject declares must be in it, so the
    conda solver (not pip inside it) provides the compiled ones."""
    import yaml

    env = yaml.safe_load((ROOT / "workflow" / "envs" / "mpsflow.yaml").read_text())
    conda = {_requirement_name(d) for d in env["dependencies"] if isinstance(d, str)}
    missing = sorted(_declared(()) - conda)
    assert not missing, f"workflow/envs/mpsflow.yaml lacks {missing} (conda has {sorted(conda)})"
