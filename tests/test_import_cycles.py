"""No import cycles among mpisph's modules, counting the imports inside functions too (a lazy import only hides a
cycle until both modules are loaded; `cli` <-> `study` through `_scene_path` was one).

The graph comes from the sources (ast), not from importing them: `from X import Y` is an edge to X.Y when that is
a module, else to X; the parent packages a module's import loads along the way are not edges.
"""
import ast
from pathlib import Path

from mpi_helpers import ROOT

#: import name -> source folder, as pyproject.toml maps them
PACKAGES = {"mpisph": ROOT / "mpisph", "mpisph.io": ROOT / "io", "mpisph.decomposition": ROOT / "decomposition",
            "mpisph.jobs": ROOT / "jobs"}


def modules(packages: dict[str, Path]) -> dict[str, tuple[Path, bool]]:
    """{module name: (file, is a package __init__)} of every .py file below the package folders."""
    out = {}
    for name, folder in packages.items():
        for path in sorted(folder.rglob("*.py")):
            parts = path.relative_to(folder).with_suffix("").parts
            if not all(p.isidentifier() for p in parts):
                continue
            is_pkg = parts[-1] == "__init__"
            mod = ".".join((name, *(parts[:-1] if is_pkg else parts)))
            out.setdefault(mod, (path, is_pkg))
    return out


def import_graph(mods: dict[str, tuple[Path, bool]]) -> dict[str, set[str]]:
    """{module: the mpisph modules it imports anywhere in its source}."""
    graph = {}
    for mod, (path, is_pkg) in mods.items():
        package = mod if is_pkg else mod.rpartition(".")[0]
        targets = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                targets |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")
                    base = base[:len(base) - node.level + 1]
                    src = ".".join(base + ([node.module] if node.module else []))
                else:
                    src = node.module
                for a in node.names:
                    targets.add(f"{src}.{a.name}" if f"{src}.{a.name}" in mods else src)
        graph[mod] = {t for t in targets if t in mods and t != mod}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(out)


def test_no_import_cycles():
    mods = modules(PACKAGES)
    assert {"mpisph.app.cli", "mpisph.app.study", "mpisph.io.snapshot", "mpisph.decomposition.errors"} <= set(mods)
    found = cycles(import_graph(mods))
    assert not found, "import cycles: " + "; ".join(" <-> ".join(c) for c in found)


def test_a_cycle_is_found(tmp_path):
    """The check fails where it should: a lazy import back, a relative `from .. import`, a package __init__."""
    pkg = tmp_path / "mpisph"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("def f():\n    from .sub.b import g\n")
    (pkg / "sub" / "__init__.py").write_text("from .c import h\n")
    (pkg / "sub" / "b.py").write_text("from .. import a\n")
    (pkg / "sub" / "c.py").write_text("import mpisph.sub\n")
    (pkg / "d.py").write_text("from mpisph import a\nfrom . import REFERENCE\n")
    graph = import_graph(modules({"mpisph": pkg}))
    assert graph["mpisph.d"] == {"mpisph.a", "mpisph"}
    assert cycles(graph) == [["mpisph.a", "mpisph.sub.b"], ["mpisph.sub", "mpisph.sub.c"]]


def _raw_imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            names.add(node.module.split(".")[0])
    return names


#: the layers, bottom first: a module imports only modules of its own layer or of the layers below (by the
#: longest matching name prefix). The ground is what every layer stands on; the scene asks the effects for their
#: keys (the registry), the solver builds the scene's particles; diagnostics, calibration, I/O and the MPI layer
#: run on a simulation; the drivers (the command line, the Python API, benchmarks, the study scripts) use all.
LAYERS = (
    ("ground", ("mpisph", "mpisph.errors", "mpisph.fieldspec", "mpisph.materials", "mpisph.exact_sum",
                "mpisph.csv_table", "mpisph.plotting", "mpisph.jobs")),
    ("physics", ("mpisph.physics",)),
    ("effects", ("mpisph.effects",)),
    ("scene", ("mpisph.scene",)),
    ("solver", ("mpisph.solver",)),
    ("run outputs", ("mpisph.diagnostics", "mpisph.calibration", "mpisph.io", "mpisph.decomposition")),
    ("drivers", ("mpisph.app", "mpisph.__main__", "mpisph.jobs.studies")),
)


def layer_of(mod: str) -> int:
    best = None
    for k, (_, prefixes) in enumerate(LAYERS):
        for pre in prefixes:
            if (mod == pre or mod.startswith(pre + ".")) and (best is None or len(pre) > best[1]):
                best = (k, len(pre))
    assert best is not None, f"{mod}: in no layer of LAYERS"
    return best[0]


def upward(graph: dict[str, set[str]]) -> list[str]:
    """'a (layer) -> b (layer)' for every import of a higher layer."""
    return sorted(f"{m} ({LAYERS[layer_of(m)][0]}) -> {t} ({LAYERS[layer_of(t)][0]})"
                  for m, targets in graph.items() for t in targets if layer_of(t) > layer_of(m))


def test_the_folders_show_the_layers():
    """Each layer imports only itself and the layers below it (LAYERS); the folders are the layers. Below the
    drivers, I/O and the MPI layer, nothing imports mpi4py, h5py, meshio or pyvista."""
    mods = modules(PACKAGES)
    graph = import_graph(mods)
    assert {"mpisph.solver.pair_loop", "mpisph.solver.simulation", "mpisph.scene.reader", "mpisph.effects",
            "mpisph.physics.kernels", "mpisph.app.api"} <= set(mods)
    assert not upward(graph), "imports of a higher layer: " + "; ".join(upward(graph))
    flat = sorted(m for m in mods if m.count(".") == 1 and not mods[m][1] and layer_of(m) != 0
                  and m != "mpisph.__main__")
    assert not flat, f"modules outside the layers' folders: {flat}"
    low = [m for m in mods if layer_of(m) <= 4 or m.startswith(("mpisph.diagnostics", "mpisph.calibration"))]
    third = {m: _raw_imports(mods[m][0]) & {"mpi4py", "h5py", "meshio", "pyvista"} for m in low}
    assert not {m: t for m, t in third.items() if t}, third


def test_an_upward_import_is_found():
    graph = {"mpisph.effects.x": {"mpisph.scene.reader"}, "mpisph.scene.reader": {"mpisph.effects"},
             "mpisph.app.cli": {"mpisph.solver.simulation"}}
    assert upward(graph) == ["mpisph.effects.x (effects) -> mpisph.scene.reader (scene)"]
