"""The package's layout: no import cycle, and no import against the layer order that the package
docstring of ctedesign states (each package's own docstring names its layer)."""

import ast
import functools
import re
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "ctedesign"


def declared_layers(package: Path = PACKAGE) -> dict[str, int]:
    """Unit (top-level module or package of ctedesign) -> layer, from the root docstring's table."""
    doc = ast.get_docstring(ast.parse((package / "__init__.py").read_text()))
    table = doc[doc.index("Layers, lowest first"):]
    layers = {}
    for line in table.splitlines():
        match = re.match(r"\s+(\d+)\s+((?:[a-z_]+ )*[a-z_]+)(?:\s{2,}|$)", line)
        if match:
            layers.update({unit: int(match.group(1)) for unit in match.group(2).split()})
    return layers


def module_name(path: Path, package: Path = PACKAGE) -> str:
    parts = [package.name, *path.relative_to(package).with_suffix("").parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


@functools.cache
def imports(package: Path = PACKAGE) -> dict[str, frozenset[str]]:
    """Module -> the package's modules it imports anywhere (module level or inside functions)."""
    paths = {module_name(p, package): p for p in package.rglob("*.py")}
    found = {}
    for name, path in paths.items():
        here = name if path.name == "__init__.py" else name.rpartition(".")[0]
        targets = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                targets.update(a.name for a in node.names if a.name.split(".")[0] == package.name)
            elif isinstance(node, ast.ImportFrom):
                base = here.split(".")[: len(here.split(".")) - node.level + 1] if node.level else []
                source = ".".join(base + ([node.module] if node.module else []))
                if source.split(".")[0] != package.name:
                    continue
                for alias in node.names:  # `from pkg import module` imports the module
                    targets.add(f"{source}.{alias.name}" if f"{source}.{alias.name}" in paths else source)
        found[name] = frozenset(t for t in targets if t != name)
    return found


def unit(module: str) -> str:
    """The layer unit of a module: its top-level module or package inside ctedesign."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def layer_violations(graph: dict[str, set[str]], layers: dict[str, int]) -> list[str]:
    """Every import of another unit that is not on a lower layer (the package root only holds the version)."""
    found = []
    for module, targets in sorted(graph.items()):
        for target in sorted(targets):
            if unit(target) == unit(module) or target == PACKAGE.name:
                continue
            if layers[unit(target)] >= layers[unit(module)]:
                found.append(f"{module} (layer {layers[unit(module)]}) imports {target} "
                             f"(layer {layers[unit(target)]})")
    return found


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on_stack, components = {}, {}, [], set(), []

    def visit(node):
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for target in graph.get(node, ()):
            if target not in index:
                visit(target)
                low[node] = min(low[node], low[target])
            elif target in on_stack:
                low[node] = min(low[node], index[target])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                components.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return components


def test_every_unit_has_a_declared_layer():
    layers = declared_layers()
    units = {unit(m) for m in imports()} - {PACKAGE.name}
    assert not units - set(layers), f"modules or packages missing from the layer table: {units - set(layers)}"
    assert not set(layers) - units, f"layer table names what does not exist: {set(layers) - units}"


def test_every_package_docstring_says_what_lives_there_and_its_layer():
    layers = declared_layers()
    for init in sorted(PACKAGE.glob("*/__init__.py")):
        doc = ast.get_docstring(ast.parse(init.read_text()))
        name = init.parent.name
        assert doc, f"{name}/__init__.py has no docstring"
        assert f"Layer {layers[name]} ({name}): imports" in doc, f"{name}: docstring must state 'Layer {layers[name]} ({name}): imports ...'"


def test_no_import_against_the_layer_order():
    assert layer_violations(imports(), declared_layers()) == []


def test_no_import_cycle():
    assert cycles(imports()) == []


def test_the_checks_can_fail():
    """The graph walk finds function-level and relative imports, and both checks report them."""
    graph = imports()
    assert "ctedesign.optimize.wrist" in graph["ctedesign.optimize"]  # package __init__, relative
    assert "ctedesign.sweep.results" in graph["ctedesign.report.sweep"]  # inside a function
    layers = declared_layers()
    upward = {**graph, "ctedesign.geometry.cte": graph["ctedesign.geometry.cte"] | {"ctedesign.study.cte"}}
    assert layer_violations(upward, layers) == ["ctedesign.geometry.cte (layer 2) imports ctedesign.study.cte "
                                                "(layer 5)"]
    sideways = {**graph, "ctedesign.wrist.statics": graph["ctedesign.wrist.statics"] | {"ctedesign.elbow.joint"}}
    assert len(layer_violations(sideways, layers)) == 1
    looped = {**graph, "ctedesign.report.common": graph["ctedesign.report.common"] | {"ctedesign.report.cte"}}
    assert cycles(looped) == [["ctedesign.report.common", "ctedesign.report.cte"]]


@pytest.mark.parametrize("layer_line", ["  2  checks geometry", "  11 cli"])
def test_the_layer_table_parses(layer_line):
    assert all(name in declared_layers() for name in layer_line.split()[1:])


#: longest module of the package, and of the command line (lines)
MAX_MODULE_LINES = 700
MAX_CLI_MODULE_LINES = 300


def test_no_module_holds_more_than_one_room():
    """Every module fits its work: none longer than MAX_MODULE_LINES, none of the command line longer
    than MAX_CLI_MODULE_LINES (a module that grows past them is split by subject)."""
    lengths = {path.relative_to(PACKAGE.parent).as_posix(): len(path.read_text().splitlines())
               for path in PACKAGE.rglob("*.py")}
    assert {p: n for p, n in lengths.items() if n > MAX_MODULE_LINES} == {}
    assert {p: n for p, n in lengths.items() if p.startswith("ctedesign/cli/") and n > MAX_CLI_MODULE_LINES} == {}
    assert len(lengths) > 80  # the walk found the package
