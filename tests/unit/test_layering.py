"""The package's layers run one way (issue 15; the layout in the README).

Every module's imports are read with ``ast``, those inside functions included, and checked:
the Numba kernels import nothing of sandsteer outside ``kernels/``; Numba is imported nowhere
else; no module imports one of a higher layer (``RANKS``); and no two modules import each
other, however long the way round (strongly connected components of the import graph). A
failure names each offending import by file and line.
"""

import ast
from pathlib import Path

PACKAGE = "sandsteer"
SRC = Path(__file__).resolve().parents[2] / "src" / PACKAGE

#: The layers, lowest first: a module may import only modules of its own rank or below. A name
#: covers the module and, with ".*", every module under the package. The most specific match
#: wins.
RANKS = {
    # 0 foundation: the package's own __init__ (its version), errors, limits, small helpers, and
    #   the Numba kernels (which import only math, numpy, numba and each other)
    "sandsteer": 0, "sandsteer.errors": 0, "sandsteer.limits": 0, "sandsteer.units": 0,
    "sandsteer.validate": 0, "sandsteer.integration": 0, "sandsteer.files": 0, "sandsteer.jsonout": 0, "sandsteer.config": 0,
    "sandsteer.kernels": 0, "sandsteer.kernels.*": 0,
    # 1 geometry and terrain
    "sandsteer.geometry": 1, "sandsteer.geometry.*": 1, "sandsteer.terrain": 1, "sandsteer.terrain.*": 1,
    # 2 the wheel force, the task, the resolution check, the rover; plots: the figures of a run
    #   and the figure helper every figure starts from (imports nothing of sandsteer)
    "sandsteer.force": 2, "sandsteer.task": 2, "sandsteer.resolution": 2, "sandsteer.rover": 2,
    "sandsteer.rover.*": 2, "sandsteer.plots": 2,
    # 3 sweeps: space, configuration, run context, progress, store, executors
    "sandsteer.sweep": 3, "sandsteer.sweep.*": 3,
    # 4 optimisation: selection, Pareto front, refinement, the FS-vs-DS comparison, their files
    "sandsteer.optimize": 4, "sandsteer.optimize.*": 4,
    # 5 the edges: experiments, the report, the command line
    "sandsteer.experiments": 5, "sandsteer.experiments.*": 5, "sandsteer.report": 5, "sandsteer.report.*": 5,
    "sandsteer.cli": 5, "sandsteer.cli.*": 5,
    # 6 python -m sandsteer
    "sandsteer.__main__": 6,
}


def module_name(path, root):
    """The dotted name of the module in ``path`` of the package whose folder is ``root``."""
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def read_modules(root):
    """{module name: (path, syntax tree)} of every .py file under ``root``."""
    return {module_name(p, root): (p, ast.parse(p.read_text(encoding="utf-8"), filename=str(p)))
            for p in sorted(root.rglob("*.py"))}


def imports(name, path, tree, known):
    """(line, imported module, top-level name) for each import in ``tree``, anywhere in the file.
    Relative imports are resolved against module ``name``; ``from P import x`` imports module
    ``P.x`` when that is one of ``known``, else ``P``."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name, alias.name.partition(".")[0]) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                module = sub if sub in known else target
                found.append((node.lineno, module, module.partition(".")[0]))
    return found


def rank(name):
    """The layer of module ``name`` (``RANKS``: the module itself, else the nearest package
    with ".*"), or None when the table has no place for it."""
    if name in RANKS:
        return RANKS[name]
    parts = name.split(".")
    for k in range(len(parts) - 1, 0, -1):
        key = ".".join(parts[:k]) + ".*"
        if key in RANKS:
            return RANKS[key]
    return None


def import_graph(modules):
    """{module: [(line, imported sandsteer module)]} of the package's own imports."""
    known = set(modules)
    graph = {}
    for name, (path, tree) in modules.items():
        graph[name] = list(dict.fromkeys((line, target) for line, target, top in imports(name, path, tree, known)
                                         if top == PACKAGE and target != name))
    return graph


def cycles(graph):
    """The strongly connected components of more than one module (Tarjan's algorithm), each
    sorted; a module importing itself is left out (it cannot happen by name)."""
    index, low, on_stack, stack, found = {}, {}, set(), [], []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for _, w in graph.get(v, ()):
            if w not in graph:
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def layering_problems(root):
    """Every breach of the four rules in the package at ``root``, one line each."""
    modules = read_modules(root)
    graph = import_graph(modules)
    problems = []

    def where(modules, name, line):
        return f"{modules[name][0].relative_to(root.parent).as_posix()}:{line}"

    for name, (path, tree) in modules.items():
        for line, target, top in imports(name, path, tree, set(modules)):
            if top == "numba" and not (name + ".").startswith(f"{PACKAGE}.kernels."):
                problems.append(f"{where(modules, name, line)}: {name} imports {target}; Numba belongs in kernels/ only")
    for name, edges in graph.items():
        mine = rank(name)
        if mine is None:
            problems.append(f"{where(modules, name, 1)}: {name} has no layer in RANKS (add it)")
            continue
        for line, target in edges:
            if (name + ".").startswith(f"{PACKAGE}.kernels.") and not (target + ".").startswith(f"{PACKAGE}.kernels."):
                problems.append(f"{where(modules, name, line)}: kernel module {name} imports {target}, "
                                "outside kernels/")
            theirs = rank(target)
            if theirs is not None and theirs > mine:
                problems.append(f"{where(modules, name, line)}: {name} (layer {mine}) imports {target} "
                                f"(layer {theirs}), a higher layer")
    for component in cycles(graph):
        steps = shortest_circle(graph, component)
        path = " -> ".join(f"{a} ({where(modules, a, line)})" for a, line, _ in steps)
        problems.append(f"import circle among {', '.join(component)}: {path} -> {steps[0][0]}")
    return problems


def shortest_circle(graph, component):
    """The shortest way round from the component's first module back to it, as (module, line of
    its import of the next, next module) steps."""
    start, inside = component[0], set(component)
    came = {start: None}
    frontier = [start]
    while frontier:
        following = []
        for v in frontier:
            for line, w in graph[v]:
                if w == start:
                    steps = [(v, line, w)]
                    while came[v] is not None:
                        u, at = came[v]
                        steps.append((u, at, v))
                        v = u
                    return steps[::-1]
                if w in inside and w not in came:
                    came[w] = (v, line)
                    following.append(w)
        frontier = following
    raise AssertionError(f"no way round {component}")


def test_the_layers_run_one_way_with_no_circles():
    problems = layering_problems(SRC)
    assert not problems, "layering broken:\n  " + "\n  ".join(problems)


def test_every_sandsteer_module_has_a_layer():
    # the rule above checks the table has a row for each module; this checks the table is read at all
    assert len(read_modules(SRC)) > 40
    assert rank("sandsteer.kernels.rover") == 0 and rank("sandsteer.cli.sweep") == 5
    assert rank("sandsteer.sweep.executors.dask") == 3 and rank("sandsteer.__main__") == 6


def test_every_folder_of_modules_is_a_package():
    # setuptools' find() leaves a folder without __init__.py out of an installed sandsteer
    folders = {p.parent for p in SRC.rglob("*.py") if "__pycache__" not in p.parts}
    assert sorted(f.relative_to(SRC).as_posix() for f in folders if not (f / "__init__.py").is_file()) == []


def _package(tmp_path, files):
    root = tmp_path / PACKAGE
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    for folder in {root, *(p.parent for p in root.rglob("*.py"))}:
        (folder / "__init__.py").touch()
    return root


def test_each_rule_names_the_offending_import_by_file_and_line(tmp_path):
    root = _package(tmp_path, {
        "kernels/stress.py": "import math\n\nfrom ..errors import InputError\n",
        "errors.py": "class InputError(ValueError):\n    pass\n",
        "force.py": "def f():\n    import numba\n",
        "rover/simulate.py": "def g():\n    from ..sweep import run\n",
        "sweep/run.py": "from .store import x\n",
        "sweep/store.py": "def h():\n    from . import run\n",
    })
    problems = layering_problems(root)
    text = "\n".join(problems)
    assert "sandsteer/kernels/stress.py:3: kernel module sandsteer.kernels.stress imports sandsteer.errors" in text
    assert "sandsteer/force.py:2: sandsteer.force imports numba; Numba belongs in kernels/ only" in text
    assert ("sandsteer/rover/simulate.py:2: sandsteer.rover.simulate (layer 2) imports sandsteer.sweep.run "
            "(layer 3), a higher layer") in text
    assert ("import circle among sandsteer.sweep.run, sandsteer.sweep.store: sandsteer.sweep.run "
            "(sandsteer/sweep/run.py:1) -> sandsteer.sweep.store (sandsteer/sweep/store.py:2) -> sandsteer.sweep.run") in text
    assert len(problems) == 4, text
