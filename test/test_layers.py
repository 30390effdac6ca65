"""docs/layers.txt's rule for child processes: ``python -m etasl_ros_control.<module>`` only of the
starting module's own package, a lower one, or a nodes/ executable (see the note in docs/layers.txt)."""
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "etasl_ros_control"


def _layers() -> dict[str, int]:
    layer = {}
    for i, line in enumerate((ROOT / "docs" / "layers.txt").read_text().splitlines()):
        for name in line.split("#", 1)[0].split():
            layer[name] = i
    return layer


def _started_modules(tree: ast.AST) -> list[str]:
    """Targets of ``[..., "-m", "etasl_ros_control.x.y", ...]`` lists."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.List):
            items = node.elts
            for a, b in zip(items, items[1:]):
                if isinstance(a, ast.Constant) and a.value == "-m" and isinstance(b, ast.Constant) \
                        and isinstance(b.value, str) and b.value.startswith("etasl_ros_control."):
                    out.append(b.value)
    return out


def test_child_processes_follow_the_layers():
    layer = _layers()
    bad, seen = [], 0
    for path in SRC.rglob("*.py"):
        own = path.relative_to(SRC).parts[0].removesuffix(".py")
        for target in _started_modules(ast.parse(path.read_text())):
            seen += 1
            top = target.split(".")[1]
            if top != own and top != "nodes" and layer[top] > layer[own]:
                bad.append(f"{path.relative_to(SRC)} starts {target} (layer {top} above {own})")
    assert seen >= 2, "the scan found none of the known child processes (rsi_process, the RSI simulator)"
    assert not bad, bad


def test_the_rule_sees_an_upward_start():
    tree = ast.parse('cmd = [sys.executable, "-m", "etasl_ros_control.sequence.peg"]')
    assert _started_modules(tree) == ["etasl_ros_control.sequence.peg"]
    assert _layers()["sequence"] > _layers()["hardware"]


def _cad_order() -> dict[str, int]:
    """cad's subpackages from the ``#   cad.<name>`` comment lines under the ``cad`` line, bottom first."""
    order = {}
    for line in (ROOT / "docs" / "layers.txt").read_text().splitlines():
        words = line.lstrip("#").split()
        if line.startswith("#") and words and words[0].startswith("cad.") and words[0].count(".") == 1:
            order[words[0].split(".")[1]] = len(order)
    return order


def _cad_imports(path: Path, tree: ast.AST) -> list[tuple[int, str]]:
    """(line, cad subpackage) of every import in ``path`` that reaches into ``etasl_ros_control.cad.<sub>``."""
    parts = path.relative_to(SRC).with_suffix("").parts
    package = ["etasl_ros_control", *parts[:-1]]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
                targets = [module + "." + a.name for a in node.names] if node.module is None else [module]
            else:
                targets = [node.module or ""]
                if node.module == "etasl_ros_control.cad":
                    targets = [node.module + "." + a.name for a in node.names]
        elif isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        else:
            continue
        for target in targets:
            tp = target.split(".")
            if tp[:2] == ["etasl_ros_control", "cad"] and len(tp) > 2:
                out.append((node.lineno, tp[2]))
    return out


def test_cad_subpackages_import_only_themselves_or_lower_ones():
    order = _cad_order()
    assert list(order) == ["model", "readers", "analysis", "generation", "runs"], order
    cad = SRC / "cad"
    found = {p.name for p in cad.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    assert found == set(order), f"cad subpackages {sorted(found)} vs docs/layers.txt {sorted(order)}"
    assert sorted(p.name for p in cad.glob("*.py")) == ["__init__.py"], "every cad module lives in a subpackage"
    bad, seen = [], 0
    for path in cad.rglob("*.py"):
        own = path.relative_to(cad).parts[0]
        if own == "__init__.py":
            continue
        for line, sub in _cad_imports(path, ast.parse(path.read_text())):
            seen += 1
            if sub not in order or order[sub] > order[own]:
                bad.append(f"cad/{path.relative_to(cad)}:{line} imports cad.{sub} (above cad.{own})")
    assert seen > 50, "the scan found too few intra-cad imports"
    assert not bad, bad


def test_the_cad_rule_sees_an_upward_import():
    path = SRC / "cad" / "readers" / "neutral.py"
    tree = ast.parse("from ..runs.sequence import run_offline\nfrom .step_reader import read_step")
    assert _cad_imports(path, tree) == [(1, "runs"), (2, "readers")]
