"""The package's layers: each imports only the layers below it, and rerun-sdk loads only where Rerun is asked for."""

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "marl_uav"

#: What each layer may import of the package (besides itself): physics knows nothing of RL, the env knows no
#: learner, the learners know the env only through its API, viz draws what it is handed.
ALLOWED = {
    "physics": set(),
    "config": set(),
    "metrics": set(),
    "multi_objective": set(),
    "viz": {"config"},
    "envs": {"config", "metrics", "multi_objective", "physics", "viz"},
    "algos": {"config", "envs", "multi_objective"},  # the env's layouts: how to read an observation
    "baselines": {"config", "envs", "metrics", "physics"},
    "references": set(),
    "experiment": {"algos", "baselines", "config", "envs", "metrics", "multi_objective", "physics", "references", "viz"},
}


def layer_imports() -> dict[str, set[str]]:
    """Each layer (a subpackage or a module of marl_uav) and the other layers its modules import."""
    graph: dict[str, set[str]] = {}
    for path in PACKAGE.rglob("*.py"):
        layer = path.relative_to(PACKAGE).parts[0].removesuffix(".py")
        names = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names.add(node.module)
            elif isinstance(node, ast.Import):
                names |= {alias.name for alias in node.names}
        used = {name.split(".")[1] for name in names if name.startswith("marl_uav.")}
        graph.setdefault(layer, set()).update(used - {layer})
    return graph


def test_each_layer_imports_only_the_layers_below_it():
    graph = layer_imports()
    for layer, allowed in ALLOWED.items():
        assert graph.get(layer, set()) <= allowed, f"{layer} imports {sorted(graph[layer] - allowed)}"


def test_no_import_circle_between_layers():
    graph = layer_imports()
    done: set[str] = set()

    def visit(layer: str, path: tuple[str, ...]) -> None:
        assert layer not in path, f"import circle: {' -> '.join((*path, layer))}"
        if layer in done:
            return
        for other in graph.get(layer, ()):
            visit(other, (*path, layer))
        done.add(layer)

    for layer in graph:
        visit(layer, ())


def imported_modules(*argv: str, cwd: Path) -> set[str]:
    """The modules ``python -X importtime ARGV`` imported."""
    done = subprocess.run([sys.executable, "-X", "importtime", *argv], capture_output=True, text=True, cwd=cwd,
                          timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    lines = [line.split("|")[-1].strip() for line in done.stderr.splitlines() if line.startswith("import time:")]
    return set(lines)


def test_training_and_evaluating_without_rerun_never_import_rerun_sdk(small, tmp_path):
    trained = imported_modules("-m", "marl_uav.train", "--config", str(small), "--episodes", "1", "--set",
                               "mission_s=20", "--out", str(tmp_path / "run"), "--no-progress", cwd=tmp_path)
    evaluated = imported_modules("-m", "marl_uav.evaluate", "--baseline", "vmr", "--episodes", "1", cwd=tmp_path)
    for modules in (trained, evaluated):
        assert "marl_uav.experiment.train" in modules or "marl_uav.experiment.evaluate" in modules
        assert not {m for m in modules if m.split(".")[0] in ("rerun", "rerun_bindings")}
