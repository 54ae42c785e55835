"""The layers of CONTRIBUTING.md, checked on the source: no import runs back up.

Every ``import`` of a ``pad_design`` module is read from the syntax tree, at module
level, inside a function (a lazy import is still a dependency) or under
``if TYPE_CHECKING:`` (an annotation is one too). A module may import its own layer
or a lower one, and the graph has no cycle.
"""

import ast
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1] / "pad_design"

#: the layers, lowest first (CONTRIBUTING.md); a module belongs to the first prefix it matches
LAYERS = (
    (
        "foundation",
        # _equations: the derivation's equations printed as numpy code; it imports nothing
        # of the package (it is generated, not derived at import), so the parameter model
        # folds the measured groups with it (params.Rigid)
        (
            "errors",
            "units",
            "io",
            "qformat",
            "margins",
            "lti",
            "_equations",
            "params",
            "params_toml",
            "data",
        ),
    ),
    ("symbolic model", ("symbolic", "model")),
    ("plant and controller", ("controller", "plant", "sampled_plant", "loop", "contact")),
    (
        "tuning and verification",
        ("verification", "load_tuning", "tuning", "tuning_report", "vd_schedule", "plotting.loop"),
    ),
    ("simulation", ("simulation", "plotting.pullout", "plotting")),
    ("identification", ("identification", "plotting.identification")),
    ("studies", ("robustness", "plotting.robustness")),
    ("firmware", ("firmware",)),
    ("command line", ("cli", "regenerate")),
)


def _modules() -> dict[str, pathlib.Path]:
    mods = {}
    for f in ROOT.rglob("*.py"):
        parts = ["pad_design", *f.relative_to(ROOT).with_suffix("").parts]
        if parts[-1] == "__init__":
            parts = parts[:-1]
        mods[".".join(parts)] = f
    return mods


MODULES = _modules()


def rank(module: str) -> int:
    """The layer index of ``module`` (the package root and its façade: the top)."""
    rel = module.removeprefix("pad_design").lstrip(".")
    if not rel:
        return len(LAYERS)  # the façade re-exports everything, lazily
    best = None
    for i, (_, prefixes) in enumerate(LAYERS):
        for p in prefixes:
            if (rel == p or rel.startswith(p + ".")) and (best is None or len(p) > best[1]):
                best = (i, len(p))
    if best is None:
        raise AssertionError(f"{module} is in no layer of tests/test_architecture.py")
    return best[0]


def _resolve(name: str) -> str | None:
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def imports(module: str) -> set[str]:
    """The pad_design modules ``module`` imports (at import time, lazily or for annotations)."""
    path = MODULES[module]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    out = set()
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*up, base] if base else up)
            # `from pkg import name`: the submodule if name is one, else pkg itself; the
            # package's __version__ is a constant the façade defines without importing
            names = [
                f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base
                for a in node.names
                if not (base == "pad_design" and a.name == "__version__")
            ]
        for n in names:
            if n.startswith("pad_design"):
                target = _resolve(n)
                if target and target != module:
                    out.add(target)
    return out


GRAPH = {m: imports(m) for m in MODULES}


@pytest.mark.parametrize("module", sorted(MODULES))
def test_no_module_imports_a_higher_layer(module):
    if module == "pad_design":
        return
    upward = sorted(t for t in GRAPH[module] if t != "pad_design" and rank(t) > rank(module))
    assert not upward, f"{module} ({LAYERS[rank(module)][0]}) imports {upward}"
    assert "pad_design" not in GRAPH[module] or rank(module) == len(LAYERS) - 1, (
        f"{module} imports the façade `pad_design` (only the CLI may)"
    )


def test_the_import_graph_has_no_cycle():
    state: dict[str, int] = {}
    path: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        path.append(m)
        for t in sorted(GRAPH[m]):
            if state.get(t) == 1:
                cycle = [*path[path.index(t) :], t]
                raise AssertionError("import cycle: " + " -> ".join(cycle))
            if t not in state:
                visit(t)
        path.pop()
        state[m] = 2

    for m in sorted(GRAPH):
        if m not in state:
            visit(m)


def test_the_checker_sees_lazy_and_relative_imports():
    """The checker itself: a lazy import inside a function and `from pad_design import x`."""
    assert (
        "pad_design._equations" in GRAPH["pad_design.plant"]
    )  # `from pad_design import _equations`
    assert "pad_design.simulation.kernel" in GRAPH["pad_design.simulation.drive"]  # lazy
    assert (
        rank("pad_design.cli.tune")
        > rank("pad_design.firmware.header")
        > rank("pad_design.tuning")
    )
    assert (
        rank("pad_design.simulation.kernel") > rank("pad_design.plant") > rank("pad_design.model")
    )
